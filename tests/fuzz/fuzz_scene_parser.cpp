// Deterministic mutation fuzzing of the scene parser and planner (issue 25), run by ctest:
//
//   fuzz_scene_parser SCENE_DIR CORPUS_DIR ITERATIONS [SEED]
//
// The seeds are the shipped scenes (SCENE_DIR, data/scenes, read in place so they never go
// stale; relative packing files resolve against it) and the hand-written edge cases of
// CORPUS_DIR (tests/fuzz/scene_corpus): files named valid-* must be read and planned, the
// others refused. Each iteration applies one to four mutations to a seed, byte-level
// (flip, insert, delete, truncate, splice with another seed) or token-level (a value
// replaced by a number of extreme magnitude, a string, an array or an inline table; a line
// duplicated, dropped, or a schema key or table header inserted), and checks with the
// shared harness that both profiles give a scene and a plan or a jamvib::Error of the input
// kind. The address space is capped and each input has an alarm, so an unbounded
// allocation or a hang fails the test too. The same SEED gives the same inputs.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "fuzz/limits.hpp"
#include "fuzz/scene_harness.hpp"

namespace fs = std::filesystem;
using Rng = std::mt19937_64;

namespace {

// Per input: a seed parses and plans in well under a millisecond.
constexpr unsigned kSecondsPerInput = 10;
// Beyond the address space in use at start; a plan at the planner's stage limit takes
// well under this.
constexpr rlim_t kExtraAddressSpace = rlim_t(1) << 30;

std::string load(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

std::size_t below(Rng& rng, std::size_t n) { return n == 0 ? 0 : std::size_t(rng() % n); }

const char* const kValues[] = {"1e308",
                               "-1e308",
                               "1e-308",
                               "4.9e-324",
                               "1e12",
                               "-1e12",
                               "9223372036854775807",
                               "-9223372036854775808",
                               "99999999999999999999",
                               "4294967297",
                               "0",
                               "-0.0",
                               "-1",
                               "1",
                               "2",
                               "100000",
                               "1000000",
                               "nan",
                               "-inf",
                               "+inf",
                               "0x7fffffffffffffff",
                               "1_000_000_000",
                               "true",
                               "1979-05-27T07:32:00Z",
                               "\"\"",
                               "\"x\"",
                               "\"single\"",
                               "\"three-disk\"",
                               "\"files\"",
                               "\"/dev/zero\"",
                               "\"/\"",
                               "\"..\"",
                               "\"../../../..\"",
                               "\"a/b\"",
                               "\"\\u0000\"",
                               "\"caf\\u00e9 \\u03b1\\u00b2 \\U0001F600\"",
                               "'literal'",
                               "\"\"\"multi\nline\"\"\"",
                               "[]",
                               "[1, 2, 3]",
                               "[1e-9, 0.2, 1e-5]",
                               "[\"vacf\", \"covariance\", \"contacts\"]",
                               "[[1], [2]]",
                               "[1, \"a\", true]",
                               "{}",
                               "{ a = 1 }",
                               "{ n = 1000000, count = 100000 }",
                               "\"unterminated"};

const char* const kLines[] = {"[scene]",
                              "[system]",
                              "[law]",
                              "[modes]",
                              "[dos]",
                              "[force_distribution]",
                              "[gamma]",
                              "[vibrate]",
                              "[sweep]",
                              "[force_map]",
                              "[peaks]",
                              "[output]",
                              "[full]",
                              "[full.system]",
                              "[full.sweep]",
                              "[full.law]",
                              "[full.sytem]",
                              "[full.full]",
                              "[[system]]",
                              "[system.inner]",
                              "[a.b.c.d.e.f.g.h]",
                              "name = \"x\"",
                              "name = \"../x\"",
                              "kind = \"generate\"",
                              "kind = \"files\"",
                              "kind = \"three-disk\"",
                              "files = [\"../packings/n32-dphi1e-4-seed16.h5\"]",
                              "count = 100000",
                              "n = 1000000",
                              "first_seed = 4611686018427387903",
                              "points = 10000",
                              "energies = [1e-6, 1e-3]",
                              "alpha = [1, 1.5, 2, 2.5, 3, 3.5, 4, 4.5]",
                              "sides = [\"single\", \"double\"]",
                              "bins = 100000",
                              "grid = 4000",
                              "mode = 1000000",
                              "perturbation = \"random\"",
                              "observe = [\"covariance\"]",
                              "figures = false",
                              "full = 1",
                              "delta_phi = [1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 0.2]",
                              "x.y.z = 1",
                              "= 1",
                              "\"\" = 1"};

// The start of the value of a "key = value" line, or npos.
std::size_t value_start(const std::string& line) {
    const std::size_t eq = line.find('=');
    if (eq == std::string::npos || line.empty() || line[0] == '#' || line[0] == '[') return std::string::npos;
    return line.find_first_not_of(' ', eq + 1);
}

std::vector<std::string> lines_of(const std::string& text) {
    std::vector<std::string> out;
    std::size_t start = 0;
    while (start <= text.size()) {
        const std::size_t end = text.find('\n', start);
        out.push_back(text.substr(start, end == std::string::npos ? std::string::npos : end - start));
        if (end == std::string::npos) break;
        start = end + 1;
    }
    return out;
}

std::string join(const std::vector<std::string>& lines) {
    std::string out;
    for (std::size_t k = 0; k < lines.size(); ++k) out += (k ? "\n" : "") + lines[k];
    return out;
}

void mutate_tokens(Rng& rng, std::string& text) {
    std::vector<std::string> lines = lines_of(text);
    if (lines.empty()) return;
    const std::size_t at = below(rng, lines.size());
    switch (below(rng, 6)) {
        case 0:
        case 1: {  // a value replaced (the whole value, or one number in an array)
            std::vector<std::size_t> values;
            for (std::size_t k = 0; k < lines.size(); ++k)
                if (value_start(lines[k]) != std::string::npos) values.push_back(k);
            if (values.empty()) break;
            std::string& line = lines[values[below(rng, values.size())]];
            const std::size_t v = value_start(line);
            const std::string with = kValues[below(rng, std::size(kValues))];
            const std::size_t digit = line.find_first_of("0123456789", v);
            if (line[v] == '[' && digit != std::string::npos && below(rng, 2) == 0) {
                const std::size_t end = line.find_first_of(",]", digit);
                line.replace(digit, end == std::string::npos ? std::string::npos : end - digit, with);
            } else {
                line.replace(v, std::string::npos, with);
            }
            break;
        }
        case 2:  // a line duplicated
            lines.insert(lines.begin() + std::ptrdiff_t(at), lines[at]);
            break;
        case 3:  // a line dropped
            lines.erase(lines.begin() + std::ptrdiff_t(at));
            break;
        case 4:  // a schema line or table header inserted
            lines.insert(lines.begin() + std::ptrdiff_t(at), kLines[below(rng, std::size(kLines))]);
            break;
        default: {  // a very long line, or a deeply nested value
            const std::size_t n = std::size_t(1) << (4 + below(rng, 14));
            const int kind = int(below(rng, 3));
            const std::string line = kind == 0   ? "description = \"" + std::string(n, 'x') + "\""
                                     : kind == 1 ? "alpha = " + std::string(n, '[') + "1" + std::string(n, ']')
                                                 : "x = " + std::string(n, '{');
            lines.insert(lines.begin() + std::ptrdiff_t(at), line);
        }
    }
    text = join(lines);
}

void mutate_bytes(Rng& rng, std::string& b, const std::vector<std::string>& corpus) {
    switch (below(rng, 5)) {
        case 0:  // truncate
            b.resize(below(rng, b.size()));
            break;
        case 1:  // flip 1 to 8 bits
            if (b.empty()) break;
            for (std::size_t k = 0, m = 1 + below(rng, 8); k < m; ++k)
                b[below(rng, b.size())] ^= char(1u << below(rng, 8));
            break;
        case 2: {  // insert bytes: NUL, a quote, a bracket, a newline, UTF-8 lead bytes, random
            static const char chars[] = {'\0', '"',  '\'', '[',        ']',        '{',       '=',
                                         '\n', '\\', '#',  char(0xc3), char(0xff), char(0xe2)};
            const std::size_t count = 1 + below(rng, 8);
            for (std::size_t k = 0; k < count; ++k) {
                const char c = below(rng, 2) ? chars[below(rng, std::size(chars))] : char(rng());
                b.insert(b.begin() + std::ptrdiff_t(below(rng, b.size() + 1)), c);
            }
            break;
        }
        case 3: {  // delete a range
            if (b.empty()) break;
            const std::size_t at = below(rng, b.size());
            b.erase(at, 1 + below(rng, 64));
            break;
        }
        default: {  // splice: a range of another seed inserted or overwriting
            const std::string& other = corpus[below(rng, corpus.size())];
            if (other.empty()) break;
            const std::size_t from = below(rng, other.size()), len = std::min(other.size() - from, 1 + below(rng, 256));
            const std::size_t at = below(rng, b.size() + 1);
            if (below(rng, 2)) b.insert(at, other, from, len);
            else b.replace(at, len, other, from, len);
        }
    }
}

bool is_valid_seed(const fs::path& p, const fs::path& scene_dir) {
    return p.parent_path() == scene_dir || p.filename().string().rfind("valid-", 0) == 0;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 4) {
        std::fprintf(stderr, "usage: %s SCENE_DIR CORPUS_DIR ITERATIONS [SEED]\n", argv[0]);
        return 2;
    }
    const fs::path scene_dir = fs::path(argv[1]), corpus_dir = fs::path(argv[2]);
    std::vector<fs::path> names;
    for (const fs::path& dir : {scene_dir, corpus_dir}) {
        std::vector<fs::path> here;
        for (const auto& e : fs::directory_iterator(dir))
            if (e.path().extension() == ".toml") here.push_back(e.path());
        std::sort(here.begin(), here.end());
        if (here.empty()) {
            std::fprintf(stderr, "fuzz: no .toml files in %s\n", dir.c_str());
            return 2;
        }
        names.insert(names.end(), here.begin(), here.end());
    }
    std::vector<std::string> corpus;
    for (const auto& n : names) corpus.push_back(load(n));
    const long iterations = std::atol(argv[3]);
    Rng rng(argc > 4 ? std::strtoull(argv[4], nullptr, 10) : 25);

    const fs::path scratch = fs::temp_directory_path() / ("jamvib-fuzz-scene-" + std::to_string(::getpid()));
    const std::string output = (scratch / "out").string(), input = (scratch / "input.toml").string();
    fs::create_directories(scratch);
    std::fprintf(stderr, "fuzz: each input is written to %s before it is parsed\n", input.c_str());
    // Relative packing files of every seed resolve against the shipped scenes' directory.
    const std::string directory = scene_dir.string();
    jamvib::fuzz::cap_address_space(kExtraAddressSpace);
    // Every seed as it is first: the valid ones must be read and planned, the others refused.
    for (std::size_t k = 0; k < names.size(); ++k) {
        jamvib::fuzz::arm_alarm(kSecondsPerInput);
        const bool valid = is_valid_seed(names[k], scene_dir);
        const auto outcome = jamvib::fuzz::parse_and_check(corpus[k], names[k].string(), directory, output);
        if ((outcome == jamvib::fuzz::SceneOutcome::accepted) != valid) {
            std::fprintf(stderr, "fuzz: seed %s was %s\n", names[k].c_str(), valid ? "refused" : "accepted");
            return 1;
        }
    }
    // Mutations of valid seeds reach the checks behind the first refusal: most picks are valid.
    std::vector<std::size_t> valid_seeds;
    for (std::size_t k = 0; k < names.size(); ++k)
        if (is_valid_seed(names[k], scene_dir)) valid_seeds.push_back(k);
    long accepted = 0, refused = 0;
    for (long it = 0; it < iterations; ++it) {
        const std::size_t pick =
            below(rng, 5) < 3 ? valid_seeds[below(rng, valid_seeds.size())] : below(rng, corpus.size());
        std::string text = corpus[pick];
        for (std::size_t m = 0, count = 1 + below(rng, 3); m < count; ++m) {
            if (below(rng, 3) < 2) mutate_tokens(rng, text);
            else mutate_bytes(rng, text, corpus);
        }
        {  // kept on a failure (the scratch directory is removed only at the end)
            std::ofstream keep(input, std::ios::binary | std::ios::trunc);
            keep << text;
        }
        jamvib::fuzz::arm_alarm(kSecondsPerInput);
        const std::string source = "mutant-" + std::to_string(it) + "-of-" + names[pick].filename().string();
        const auto outcome = jamvib::fuzz::parse_and_check(text, source, directory, output);
        (outcome == jamvib::fuzz::SceneOutcome::accepted ? accepted : refused) += 1;
        if (it % 2000 == 0)
            std::fprintf(stderr, "fuzz: iteration %ld (seed file %s)\n", it, names[pick].filename().c_str());
    }
    jamvib::fuzz::arm_alarm(0);
    std::error_code ec;
    fs::remove_all(scratch, ec);
    std::printf("fuzz: %ld mutated scenes: %ld read and planned, %ld refused with an input error\n", iterations,
                accepted, refused);
    return 0;
}
