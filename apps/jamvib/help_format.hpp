#pragma once
// How every --help lists an option: its name, the kind of value it takes, whether it is
// required, then its description followed by its default.
#include <CLI/CLI.hpp>

namespace jamvib::cli {

class HelpFormatter : public CLI::Formatter {
public:
    /// " COUNT", " NUMBER>0", " TEXT ...", " REQUIRED": the value's kind, not the C++ type.
    std::string make_option_opts(const CLI::Option* opt) const override;
    /// The description, then "(default: X)" where the option has one.
    std::string make_option_desc(const CLI::Option* opt) const override;
};

}  // namespace jamvib::cli
