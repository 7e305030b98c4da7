#include "h5md.hpp"

#include <pwd.h>
#include <unistd.h>

#include <cstdint>
#include <mutex>
#include <vector>

#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/version.hpp"

namespace jamvib {

namespace {
// H5MD names one author per file; a name longer than this is not a name.
constexpr std::size_t kMaxAuthorBytes = 256;

std::mutex author_mutex;
std::string& author_override() {
    static std::string name;
    return name;
}

std::string login_name() {
    // getpwuid reads the account database, not the environment: the default does not change
    // with a shell's variables.
    if (const passwd* pw = ::getpwuid(::geteuid()); pw && pw->pw_name && *pw->pw_name) return pw->pw_name;
    return "unknown";
}
}  // namespace

std::string file_author() {
    std::lock_guard lock(author_mutex);
    return author_override().empty() ? login_name() : author_override();
}

void set_file_author(const std::string& name, const std::string& source) {
    JAMVIB_VERIFY(name.size() <= kMaxAuthorBytes, source + ": the author name has " + std::to_string(name.size())
                                                      + " bytes, more than " + std::to_string(kMaxAuthorBytes));
    for (unsigned char c : name)
        JAMVIB_VERIFY(c >= 0x20 && c != 0x7f, source + ": the author name '" + name
                                                  + "' holds a control character (code " + std::to_string(int(c))
                                                  + ")");
    JAMVIB_VERIFY(name.empty() || name.find_first_not_of(' ') != std::string::npos,
                  source + ": the author name is blank");
    std::lock_guard lock(author_mutex);
    author_override() = name;
}

namespace h5md {

h5::File create_file(const std::string& path) {
    h5::File f = h5::File::create(path);
    f.make_group("/h5md");
    f.write_attribute("/h5md", "version", std::vector<std::int32_t>{1, 1});
    f.write_attribute("/h5md/author", "name", file_author());
    f.write_attribute("/h5md/creator", "name", std::string("jamvib"));
    f.write_attribute("/h5md/creator", "version", version_long());
    f.write_attribute("/h5md/modules/units", "version", std::vector<std::int32_t>{1, 0});
    f.write_attribute("/h5md/modules/units", "system", std::string(unit_system));
    return f;
}

void write_particles_group(h5::File& f, const std::string& connectivity, const std::string& group) {
    f.write_reference_attribute(connectivity, "particles_group", group);
}

}  // namespace h5md
}  // namespace jamvib
