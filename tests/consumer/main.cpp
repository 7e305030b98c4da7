// Links against the installed library: makes a small packing and checks its force balance.
#include <cstdio>
#include <jamvib/jamvib.hpp>

int main() {
    jamvib::JammingOptions o;
    o.n = 16;
    o.delta_phi = 1e-3;
    o.seed = 3;
    const jamvib::Packing p = jamvib::make_jammed_packing(o);
    const auto s = jamvib::summarize(p, jamvib::PairLaw{});
    std::printf("jamvib %s: N = %zu, phi = %.6f, residual = %.2e\n", jamvib::version().c_str(), s.n, s.phi,
                s.max_force_residual);
    return (s.n == 16 && s.max_force_residual < 1e-6) ? 0 : 1;
}
