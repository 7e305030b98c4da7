#pragma once
/// \file jamvib.hpp
/// Umbrella header: everything a user of the library needs.
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/forces.hpp"
#include "jamvib/hessian.hpp"
#include "jamvib/io.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/law.hpp"
#include "jamvib/minimize.hpp"
#include "jamvib/neighbors.hpp"
#include "jamvib/packing.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/version.hpp"
#include "jamvib/spectrum.hpp"
