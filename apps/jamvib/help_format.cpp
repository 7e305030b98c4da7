#include "help_format.hpp"

namespace jamvib::cli {

namespace {

// CLI11 names a value "TYPE:VALIDATOR"; the validator's name says more ("COUNT >= 1",
// "NUMBER > 0"), the C++ type (UINT, FLOAT) less.
std::string value_kind(const CLI::Option* opt) {
    const std::string name = opt->get_type_name();
    const auto colon = name.find(':');
    if (colon != std::string::npos && colon + 1 < name.size()) return name.substr(colon + 1);
    if (name == "UINT" || name == "INT") return "INTEGER";
    if (name == "FLOAT") return "NUMBER";
    return name;
}

}  // namespace

std::string HelpFormatter::make_option_opts(const CLI::Option* opt) const {
    if (!opt->get_option_text().empty()) return " " + opt->get_option_text();
    std::string out;
    if (opt->get_type_size() != 0) {
        const std::string kind = value_kind(opt);
        if (!kind.empty()) out += " " + kind;
        if (opt->get_expected_max() == CLI::detail::expected_max_vector_size) out += " ...";
        if (opt->get_required()) out += " REQUIRED";
    }
    std::string excluded;
    for (const CLI::Option* x : opt->get_excludes()) excluded += (excluded.empty() ? "" : ", ") + x->get_name();
    if (!excluded.empty()) out += " (not with " + excluded + ")";
    return out;
}

std::string HelpFormatter::make_option_desc(const CLI::Option* opt) const {
    std::string out = opt->get_description();
    // Flags have no value to default; an empty default string means "none" (or the
    // description says what is chosen when the option is not given).
    // Descriptions that already say their default ("default: the file's alpha") keep theirs.
    if (opt->get_type_size() != 0 && !opt->get_default_str().empty() && !opt->get_required()
        && out.find("default") == std::string::npos)
        out += " (default: " + opt->get_default_str() + ")";
    return out;
}

}  // namespace jamvib::cli
