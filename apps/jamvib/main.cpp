// jamvib: command-line interface to the library. Exit status: 0 success, 2 bad input
// (file, value or flag), 1 any other failure. No stack traces reach the user.
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <optional>

#include "checks.hpp"
#include "command.hpp"
#include "help_format.hpp"
#include "io/temporaries.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/log.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/threads.hpp"
#include "jamvib/version.hpp"
#include "stderr_log.hpp"

namespace jamvib::cli {

std::vector<Command>& registry() {
    static std::vector<Command> commands;
    return commands;
}

namespace {
bool quiet = false;  // --quiet: no progress display even on a terminal
}  // namespace

bool progress_enabled() { return !quiet && ::isatty(STDERR_FILENO) == 1; }

Progress::Progress(std::string label) : label_(std::move(label)), enabled_(progress_enabled()) {}
Progress::~Progress() { done(); }
void Progress::update(const std::string& text, double fraction) {
    if (!enabled_) return;
    if (std::abs(fraction - last_) < 0.002 && dirty_) return;
    last_ = fraction;
    std::fprintf(stderr, "\r\033[K%s: %3.0f%% %s", label_.c_str(), 100.0 * std::clamp(fraction, 0.0, 1.0),
                 text.c_str());
    std::fflush(stderr);
    dirty_ = true;
}
void Progress::done() {
    if (enabled_ && dirty_) {
        std::fprintf(stderr, "\r\033[K");
        std::fflush(stderr);
    }
    dirty_ = false;
}

void print_json(const nlohmann::json& j) { std::cout << j.dump() << std::endl; }

std::pair<double, double> parse_range(const std::string& text, const std::string& flag) {
    const auto colon = text.find(':');
    if (colon == std::string::npos) input_error(flag + ": expected LO:HI, got '" + text + "'");
    try {
        std::size_t used = 0;
        const double a = std::stod(text.substr(0, colon), &used);
        if (used != colon) throw std::invalid_argument("trailing");
        const std::string rest = text.substr(colon + 1);
        const double b = std::stod(rest, &used);
        if (used != rest.size()) throw std::invalid_argument("trailing");
        return {a, b};
    } catch (const std::exception&) {
        input_error(flag + ": expected two numbers LO:HI, got '" + text + "'");
    }
}

}  // namespace jamvib::cli

namespace {
// PETSc/SLEPc options are single-dash words with an underscore (-eps_nev 10, -st_type sinvert,
// -mat_mumps_icntl_14 50, -log_view); they go to PETSc, the rest to CLI11.
bool is_petsc_option(const std::string& a) {
    return a.size() > 2 && a[0] == '-' && a[1] != '-' && std::isalpha(static_cast<unsigned char>(a[1]))
           && a.find('_') != std::string::npos && a.find('=') == std::string::npos;
}

// The first word of a PETSc-style option names the object it configures; a word PETSc,
// SLEPc and jamvib do not know is a typo, refused before any work (-eps_tol abc and a
// misspelled -eps_nevv are caught by the solver and after the run, see run_command).
bool known_petsc_prefix(const std::string& option) {
    static const char* const prefixes[] = {"eps", "st",  "bv",    "ds",      "rg",     "fn",      "ksp",    "pc",
                                           "mat", "vec", "log",   "options", "malloc", "info",    "jamvib", "svd",
                                           "pep", "nep", "mfn",   "lme",     "sys",    "viewer",  "on",     "no",
                                           "fp",  "mpi", "petsc", "slepc",   "check",  "history", "memory", "objects"};
    const std::string word = option.substr(1, option.find('_') - 1);
    for (const char* p : prefixes)
        if (word == p) return true;
    return false;
}

// Whether the word after PETSc option \p option is its value. PETSc cannot say which options
// take one, so: a viewer option (-eps_view, -log_view, -ksp_monitor, ...) takes only a viewer
// (a word with ':' or a viewer type), and no option but -options_file and *_filename takes an
// existing file, which is a command's own positional (jamvib modes -eps_view p.h5).
bool takes_value(const std::string& option, const std::string& next) {
    if (next.empty() || (next[0] == '-' && std::isalpha(static_cast<unsigned char>(next[1])))) return false;
    auto ends_with = [&](const char* tail) {
        const std::string t = tail;
        return option.size() >= t.size() && option.compare(option.size() - t.size(), t.size(), t) == 0;
    };
    const bool viewer = ends_with("_view") || ends_with("_monitor") || ends_with("_monitor_all")
                        || ends_with("_converged_reason") || ends_with("_view_values") || ends_with("_view_vectors")
                        || ends_with("_view_mat") || ends_with("_view_pre");
    if (viewer) {
        static const char* const types[] = {"ascii", "draw", "binary", "hdf5", "socket", "stdout", "stderr", "vtk"};
        if (next.find(':') != std::string::npos) return true;
        for (const char* t : types)
            if (next == t) return true;
        return false;
    }
    if (option == "-options_file" || ends_with("_filename")) return true;
    std::error_code ec;
    return !std::filesystem::is_regular_file(next, ec);
}

// Errors found before MPI is initialized (flags, unknown options) are printed by the
// launcher's rank 0 only: every rank finds the same error.
bool first_launched_rank() {
    for (const char* var : {"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK", "MV2_COMM_WORLD_RANK"})
        if (const char* v = std::getenv(var)) return std::string(v) == "0";
    return true;
}

// The most threads --threads and $JAMVIB_THREADS accept (a typo such as 10000 is refused
// rather than started).
constexpr unsigned max_threads = 4096;

// The thread count of the library's hot loops: --threads N, else $JAMVIB_THREADS, else the
// library's default (hardware threads / MPI ranks on this node). 0 with a message on bad input.
unsigned resolve_threads(unsigned flag, std::string& error) {
    if (flag > 0) return flag;
    const char* env = std::getenv("JAMVIB_THREADS");
    if (env == nullptr) return jamvib::hardware_threads_per_rank();
    const std::string text = env;
    unsigned long value = 0;
    std::size_t used = 0;
    try {
        value = std::stoul(text, &used);
    } catch (const std::exception&) {
        used = 0;
    }
    if (used == 0 || used != text.size() || text[0] == '-' || text[0] == '+' || value < 1 || value > max_threads) {
        error = "$JAMVIB_THREADS: expected a whole number of threads from 1 to " + std::to_string(max_threads)
                + ", got '" + text + "'";
        return 0;
    }
    return unsigned(value);
}

// SIGINT, SIGTERM, SIGHUP (Ctrl-C, kill, mpirun passing either on): the pending output
// temporaries are removed, then the signal ends the process as it would have. Installed after
// PETSc's initialization, whose own handler for these would abort without removing them.
extern "C" void end_on_signal(int signal_number) {
    jamvib::detail::remove_pending_temporaries();
    std::signal(signal_number, SIG_DFL);
    std::raise(signal_number);
}

void remove_temporaries_on_signals() {
    for (int s : {SIGINT, SIGTERM, SIGHUP}) std::signal(s, end_on_signal);
    // A file-size limit (ulimit -f) then fails the write (EFBIG), which is reported with the
    // output's name and status 1, instead of killing the process with the temporary left.
    std::signal(SIGXFSZ, SIG_IGN);
}

// How long a rank that failed waits for the others to reach the end of the command before
// it ends them all (they may be blocked in a collective that waits for the failed rank).
constexpr double failure_agreement_seconds = 10.0;

// Runs one subcommand: bad input exits 2 and anything else 1, with one message (under
// mpirun: printed once, by rank 0, and every rank exits with the same status).
int run_command(const std::string& name, const std::function<int()>& run,
                const std::vector<std::string>& petsc_options) {
    using namespace jamvib;
    const std::string prefix = "jamvib " + name + ": error: ";
    for (std::size_t k = 0; k < petsc_options.size(); ++k)
        if (is_petsc_option(petsc_options[k]) && !known_petsc_prefix(petsc_options[k])) {
            if (first_launched_rank())
                std::cerr << prefix << "unknown option " << petsc_options[k]
                          << " (not a PETSc, SLEPc or jamvib option; see jamvib " << name << " --help)\n";
            return 2;
        }
    std::optional<Session> session;
    int status = 0;
    std::string message;
    // The exit status of \p step (0, or 2 for bad input and 1 otherwise, with its message).
    auto attempt = [&](const std::function<void()>& step) {
        try {
            step();
            return 0;
        } catch (const Error& e) {
            message = prefix + e.what();
            return e.kind() == ErrorKind::input ? 2 : 1;
        } catch (const std::bad_alloc&) {
            message = prefix + "out of memory";
        } catch (const std::exception& e) {
            message = prefix + e.what();
        } catch (...) {
            message = prefix + "unknown failure";
        }
        return 1;
    };
    int failure = attempt([&] {
        session.emplace(petsc_options);
        remove_temporaries_on_signals();
        status = run();
    });
    if (world_size() > 1) {
        const Outcome outcome = agree_on_outcome(failure, message, failure_agreement_seconds);
        if (!outcome.agreed) {
            std::cerr << message << " (MPI rank " << world_rank() << "; stopping all ranks)\n";
            std::cerr.flush();
            abort_all_ranks(failure);
        }
        if (outcome.any_failed) {
            if (world_rank() == 0)
                std::cerr << outcome.message
                          << (outcome.failed_rank > 0 ? " (MPI rank " + std::to_string(outcome.failed_rank) + ")" : "")
                          << "\n";
            return outcome.status;
        }
    } else if (failure) {
        std::cerr << message << "\n";
        return failure;
    }
    // Every rank finished the command: an option that no rank read is refused (commands that
    // write outputs have refused it before writing them). Collective, so every rank decides alike.
    failure = attempt([] { cli::refuse_unused_petsc_options(cli::OptionRanks::every_rank); });
    if (failure) {
        if (world_rank() == 0) std::cerr << message << "\n";
        return failure;
    }
    return status;
}
}  // namespace

int main(int argc, char** argv) {
    using namespace jamvib;
    std::vector<std::string> petsc_options, cli_args;
    for (int k = 1; k < argc; ++k) {
        const std::string a = argv[k];
        if (is_petsc_option(a)) {
            petsc_options.push_back(a);
            if (k + 1 < argc && takes_value(a, argv[k + 1])) petsc_options.push_back(argv[++k]);
        } else {
            cli_args.push_back(a);
        }
    }
    std::reverse(cli_args.begin(), cli_args.end());  // CLI11 takes a reversed vector
    CLI::App app{"jamvib " + version() + ": vibrations of jammed disk packings"};
    app.set_version_flag("--version", "jamvib " + version_long());
    app.require_subcommand(1);
    // Every --help shows each option's default (subcommands inherit this setting).
    app.option_defaults()->always_capture_default();
    app.formatter(std::make_shared<cli::HelpFormatter>());
    // The library's traces (jamvib/log.hpp), before or after the subcommand's name; the
    // variables JAMVIB_DEBUG_<TOPIC> turn topics on as well.
    std::string log_flag;
    bool verbose = false;
    app.add_option("--log", log_flag,
                   "print the library's trace of these topics on stderr, comma-separated (" + apps::log_topic_list()
                       + "; also JAMVIB_DEBUG_<TOPIC>=1)");
    app.add_flag("--verbose", verbose, "print the library's trace of every topic on stderr");
    app.fallthrough();
    std::vector<std::pair<CLI::App*, std::function<int()>>> runners;
    // Every command reads or makes packings, whose neighbour search is threaded at large N,
    // so every command takes --threads (one registration point, here).
    unsigned threads_flag = 0;
    const std::string threads_help =
        "threads of the hot loops (FIRE, neighbour search, MD and its observers; results are "
        "bit-reproducible for a given count) (default: $JAMVIB_THREADS, else hardware threads / MPI ranks on this node "
        "= "
        + std::to_string(hardware_threads_per_rank()) + ")";
    // The author every output file records (H5MD /h5md/author@name).
    std::string author_flag;
    bool author_given = false;
    const std::string author_help =
        "author recorded in every output file (H5MD /h5md/author@name) (default: $JAMVIB_AUTHOR, else the login name "
        "= "
        + jamvib::file_author() + ")";
    for (auto& c : cli::registry()) {
        CLI::App* sub = app.add_subcommand(c.name, c.description);
        runners.emplace_back(sub, c.setup(*sub));
        // --quiet and --threads on every command that runs (the leaves of commands with
        // subcommands of their own).
        std::vector<CLI::App*> leaves = sub->get_subcommands({});
        if (leaves.empty()) leaves.push_back(sub);
        for (CLI::App* leaf : leaves) {
            leaf->add_flag("-q,--quiet", cli::quiet, "no progress display (shown only on a terminal otherwise)");
            leaf->add_option("--threads", threads_flag, threads_help)->check(cli::count_in(1, max_threads));
            leaf->add_option("--author", author_flag, author_help)->type_name("NAME")->each([&](const std::string&) {
                author_given = true;
            });
        }
    }
    try {
        // CLI11 reports a mistyped command as "A subcommand is required": name it instead.
        if (!cli_args.empty() && !cli_args.back().empty() && cli_args.back()[0] != '-') {
            const std::string& word = cli_args.back();
            std::string names;
            bool known = false;
            for (const auto& c : cli::registry()) {
                known = known || c.name == word;
                names += (names.empty() ? "" : ", ") + c.name;
            }
            if (!known) {
                if (first_launched_rank())
                    std::cerr << "jamvib: error: unknown command '" << word << "' (commands: " << names << ")\n";
                return 2;
            }
        }
        app.parse(cli_args);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        if (first_launched_rank()) std::cerr << "jamvib: error: " << e.what() << "\n";
        return 2;
    }
    try {
        std::vector<std::string> topics = apps::environment_log_topics();
        if (app.count("--log") > 0) {
            const std::vector<std::string> named = apps::parse_log_topics(log_flag, "--log");
            topics.insert(topics.end(), named.begin(), named.end());
        }
        if (verbose) topics = log_topics();
        apps::install_stderr_log(std::move(topics));
    } catch (const Error& e) {
        if (first_launched_rank()) std::cerr << "jamvib: error: " << e.what() << "\n";
        return 2;
    }
    std::string threads_error;
    const unsigned threads = resolve_threads(threads_flag, threads_error);
    if (threads == 0) {
        if (first_launched_rank()) std::cerr << "jamvib: error: " << threads_error << "\n";
        return 2;
    }
    set_thread_count(threads);
    try {
        if (author_given) {
            JAMVIB_VERIFY(!author_flag.empty(), "--author: the author name is empty");
            set_file_author(author_flag, "--author");
        } else if (const char* env = std::getenv("JAMVIB_AUTHOR"); env != nullptr && *env != '\0') {
            set_file_author(env, "$JAMVIB_AUTHOR");
        }
    } catch (const Error& e) {
        if (first_launched_rank()) std::cerr << "jamvib: error: " << e.what() << "\n";
        return 2;
    }
    for (auto& [sub, run] : runners) {
        if (!sub->parsed()) continue;
        return run_command(sub->get_name(), run, petsc_options);
    }
    return 2;
}
