#include "core/process.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>

extern char** environ;

namespace jamvib::detail {

namespace {
// posix_spawn_file_actions_t / posix_spawnattr_t owners, so that every exit path frees them.
struct FileActions {
    posix_spawn_file_actions_t a;
    FileActions() { posix_spawn_file_actions_init(&a); }
    ~FileActions() { posix_spawn_file_actions_destroy(&a); }
};
struct Fd {
    int fd = -1;
    ~Fd() { close_now(); }
    void close_now() {
        if (fd >= 0) ::close(fd);
        fd = -1;
    }
};
}  // namespace

ProcessResult run_process(const std::vector<std::string>& argv, const ProcessOptions& options) {
    ProcessResult result;
    if (argv.empty()) {
        result.error = "empty command";
        return result;
    }
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    // The environment: the caller's, with the requested entries replaced or added.
    std::map<std::string, std::string> env;
    std::vector<std::string> order;
    for (char** e = environ; e && *e; ++e) {
        const std::string entry(*e);
        const auto eq = entry.find('=');
        const std::string name = entry.substr(0, eq);
        if (!env.count(name)) order.push_back(name);
        env[name] = eq == std::string::npos ? "" : entry.substr(eq + 1);
    }
    for (const auto& [name, value] : options.environment) {
        if (!env.count(name)) order.push_back(name);
        env[name] = value;
    }
    std::vector<std::string> env_storage;
    for (const auto& name : order) env_storage.push_back(name + "=" + env[name]);
    std::vector<char*> envp;
    for (auto& e : env_storage) envp.push_back(e.data());
    envp.push_back(nullptr);

    FileActions actions;
    Fd out_file, pipe_read, pipe_write;
    if (!options.stdout_path.empty()) {
        out_file.fd = ::open(options.stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
        if (out_file.fd < 0) {
            result.error = "cannot open " + options.stdout_path + ": " + std::strerror(errno);
            return result;
        }
        posix_spawn_file_actions_adddup2(&actions.a, out_file.fd, STDOUT_FILENO);
    }
    if (options.capture) {
        int fds[2];
        if (::pipe2(fds, O_CLOEXEC) != 0) {
            result.error = std::string("pipe: ") + std::strerror(errno);
            return result;
        }
        pipe_read.fd = fds[0];
        pipe_write.fd = fds[1];
        posix_spawn_file_actions_adddup2(&actions.a, pipe_write.fd, STDOUT_FILENO);
        posix_spawn_file_actions_adddup2(&actions.a, pipe_write.fd, STDERR_FILENO);
    }
    pid_t pid = 0;
    const int rc = posix_spawnp(&pid, args[0], &actions.a, nullptr, args.data(), envp.data());
    out_file.close_now();
    pipe_write.close_now();
    if (rc != 0) {
        result.error = std::strerror(rc);
        return result;
    }
    if (options.capture) {
        char buf[4096];
        for (;;) {
            const ssize_t got = ::read(pipe_read.fd, buf, sizeof buf);
            if (got > 0) result.output.append(buf, std::size_t(got));
            else if (got == 0 || errno != EINTR) break;
        }
    }
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
    // posix_spawnp reports a missing program as exit status 127 of the child (glibc).
    result.started = !(WIFEXITED(status) && WEXITSTATUS(status) == 127 && !program_available(argv[0]));
    result.status = WIFEXITED(status) ? WEXITSTATUS(status) : WIFSIGNALED(status) ? 128 + WTERMSIG(status) : -1;
    if (!result.started) result.error = argv[0] + ": not found";
    return result;
}

bool program_available(const std::string& program) {
    if (program.empty()) return false;
    if (program.find('/') != std::string::npos) return ::access(program.c_str(), X_OK) == 0;
    const char* path = std::getenv("PATH");
    std::string dirs = path ? path : "/usr/bin:/bin";
    std::size_t start = 0;
    while (start <= dirs.size()) {
        const std::size_t end = dirs.find(':', start);
        std::string d = dirs.substr(start, end == std::string::npos ? std::string::npos : end - start);
        if (d.empty()) d = ".";
        const std::string candidate = d + "/" + program;
        std::error_code ec;
        if (std::filesystem::is_regular_file(candidate, ec) && ::access(candidate.c_str(), X_OK) == 0) return true;
        if (end == std::string::npos) break;
        start = end + 1;
    }
    return false;
}

std::string quoted_command(const std::vector<std::string>& argv) {
    std::string out;
    for (const auto& a : argv) out += (out.empty() ? "'" : " '") + a + "'";
    return out;
}

}  // namespace jamvib::detail
