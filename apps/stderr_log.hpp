#pragma once
// The programs' handler for the library's logging hook (jamvib/log.hpp): one line per
// message on stderr, "[topic] message". Shared by the CLI and the benchmark executables.
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "jamvib/error.hpp"
#include "jamvib/log.hpp"

namespace jamvib::apps {

/// "jamming, fire, newton, block": the topics for help texts and messages.
inline std::string log_topic_list() {
    std::string list;
    for (const std::string& t : log_topics()) list += (list.empty() ? "" : ", ") + t;
    return list;
}

/// The topics of a comma-separated \p value of \p flag ("jamming,fire"), each one of
/// log_topics(); an input error naming the flag and the word otherwise.
inline std::vector<std::string> parse_log_topics(const std::string& value, const std::string& flag) {
    std::vector<std::string> topics;
    std::size_t begin = 0;
    while (true) {
        const std::size_t end = std::min(value.find(',', begin), value.size());
        const std::string word = value.substr(begin, end - begin);
        const auto& known = log_topics();
        if (std::find(known.begin(), known.end(), word) == known.end())
            input_error(flag + ": unknown topic '" + word + "' in '" + value + "' (topics: " + log_topic_list() + ")");
        topics.push_back(word);
        if (end == value.size()) return topics;
        begin = end + 1;
    }
}

/// The topics whose variable JAMVIB_DEBUG_<TOPIC> is set (to anything) in the environment.
inline std::vector<std::string> environment_log_topics() {
    std::vector<std::string> topics;
    for (const std::string& t : log_topics()) {
        std::string variable = "JAMVIB_DEBUG_";
        for (char c : t) variable += char(std::toupper(static_cast<unsigned char>(c)));
        if (std::getenv(variable.c_str()) != nullptr) topics.push_back(t);
    }
    return topics;
}

/// Prints warnings of every topic, and every message of \p topics, on stderr. On a terminal
/// each line first clears the CLI's in-place progress line (which redraws at its next update).
inline void install_stderr_log(std::vector<std::string> topics) {
    const bool terminal = ::isatty(STDERR_FILENO) == 1;
    set_log_handler(
        [terminal](LogLevel, std::string_view topic, std::string_view message) {
            // (one call per line: stdio locks the stream, so lines from threads do not interleave)
            std::fprintf(stderr, "%s[%.*s] %.*s\n", terminal ? "\r\033[K" : "", int(topic.size()), topic.data(),
                         int(message.size()), message.data());
        },
        LogFilter{LogLevel::warning, std::move(topics)});
}

}  // namespace jamvib::apps
