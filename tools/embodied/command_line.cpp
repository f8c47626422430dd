#include "tools/embodied/command_line.h"

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>

namespace ep::cli {
namespace {

CLI::Validator counting(uint64_t min, const char* what) {
  return CLI::Validator(
      [min, what](std::string& s) -> std::string {
        bool digits = !s.empty() && s.size() <= 10;
        for (char c : s) digits = digits && c >= '0' && c <= '9';
        const uint64_t v = digits ? std::strtoull(s.c_str(), nullptr, 10) : 0;
        if (!digits || v < min || v > 0xFFFFFFFFull) return "'" + s + "' is not " + what;
        return {};
      },
      "", what);
}

// CLI11's help layout with the descriptions wrapped at kWidth columns and one blank line
// between the option groups.
class HelpFormatter : public CLI::Formatter {
 public:
  static constexpr size_t kWidth = 110;

  std::string make_option(const CLI::Option* opt, bool is_positional) const override {
    const std::string left = "  " + make_option_name(opt, is_positional) + make_option_opts(opt);
    const size_t column = get_column_width();
    std::string out = left;
    size_t at = left.size();
    if (at + 1 >= column) out += "\n", at = 0;
    std::istringstream words(make_option_desc(opt));
    std::string word;
    bool line_start = true;
    while (words >> word) {
      if (!line_start && at + 1 + word.size() > kWidth) out += "\n", at = 0, line_start = true;
      if (at < column) out.append(column - at, ' '), at = column;
      if (!line_start) out += ' ', ++at;
      out += word;
      at += word.size();
      line_start = false;
    }
    return out + "\n";
  }

  // CLI11 puts a blank line both before a group and between groups: one is enough.
  std::string make_group(std::string group, bool is_positional, std::vector<const CLI::Option*> opts) const override {
    std::string out = group + ":\n";
    for (const CLI::Option* o : opts) out += make_option(o, is_positional);
    return is_positional ? out + "\n" : out;
  }
  std::string make_footer(const CLI::App* app) const override {
    const std::string f = CLI::Formatter::make_footer(app);
    return f.empty() || f.back() == '\n' ? f : f + "\n";
  }
  std::string make_usage(const CLI::App* app, std::string name) const override {
    return CLI::Formatter::make_usage(app, std::move(name)) + "\n";
  }
};

}  // namespace

const CLI::Validator& count_check() {
  static const CLI::Validator v = counting(0, "a count");
  return v;
}

const CLI::Validator& positive_count_check() {
  static const CLI::Validator v = counting(1, "a positive count");
  return v;
}

CLI::Validator choice_check(std::vector<std::string> choices) {
  return CLI::Validator(
      [choices](std::string& s) -> std::string {
        for (const std::string& c : choices) {
          if (s == c) return {};
        }
        std::string list;
        for (size_t i = 0; i < choices.size(); ++i) {
          list += (i == 0 ? "" : i + 1 == choices.size() ? " or " : ", ") + choices[i];
        }
        return "'" + s + "' is not " + list;
      },
      "", "CHOICE");
}

std::string choices_text(const std::vector<std::string>& choices) {
  std::string t;
  for (const std::string& c : choices) t += (t.empty() ? "" : "|") + c;
  return t;
}

CommandLine::CommandLine(std::string command, std::string description)
    : command_(std::move(command)), app_(std::move(description), "embodied " + command_) {
  app_.option_defaults()->always_capture_default();
  // A repeated option takes its last value, as the hand-written parsers did (scripts append
  // overrides to a fixed command line).
  app_.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  app_.formatter(std::make_shared<HelpFormatter>());
  app_.get_formatter()->column_width(36);
}

void CommandLine::exclusive(CLI::Option* a, CLI::Option* b, std::string reason) {
  a->excludes(b);
  exclusions_.push_back({a->get_name(), b->get_name(), std::move(reason)});
}

void CommandLine::allow_config_file() {
  app_.set_config("--config", "", "read options from FILE (key = value lines: docs/config-file.md); the command line wins")
      ->type_name("FILE")
      ->default_str("");
  app_.allow_config_extras(CLI::config_extras_mode::error);
}

std::string CommandLine::explain(const CLI::ParseError& e) const {
  const std::string what = e.what();
  if (dynamic_cast<const CLI::FileError*>(&e)) return "--config: " + what;
  if (dynamic_cast<const CLI::ConfigError*>(&e)) {
    const CLI::Option* config = app_.get_config_ptr();
    const std::string file = config && config->count() ? "--config " + config->as<std::string>() : "--config";
    // CLI11 says "INI was not able to parse KEY" (and "SECTION.++" for a [section] line).
    const std::string unparsed = "INI was not able to parse ";
    if (what.rfind(unparsed, 0) == 0) {
      const std::string key = what.substr(unparsed.size());
      if (key.size() > 3 && key.compare(key.size() - 3, 3, ".++") == 0) {
        return file + ": [" + key.substr(0, key.size() - 3) + "]: the file has no sections, only key = value lines";
      }
      return file + ": unknown key '" + key + "' ('embodied " + command_ + " --help' lists the options)";
    }
    return file + ": " + what;
  }
  if (dynamic_cast<const CLI::ExcludesError*>(&e)) {
    for (const Exclusion& x : exclusions_) {
      if (what == x.a + " excludes " + x.b || what == x.b + " excludes " + x.a) return x.a + " and " + x.b + " " + x.reason;
    }
  }
  if (dynamic_cast<const CLI::ExtrasError*>(&e)) return what + " ('embodied " + command_ + " --help' lists the options)";
  return what;
}

std::optional<int> CommandLine::parse(int argc, char** argv) {
  try {
    app_.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app_.help().c_str(), stdout);
    return 0;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "embodied %s: %s\n", command_.c_str(), explain(e).c_str());
    return 2;
  }
  return std::nullopt;
}

int CommandLine::refuse(const Status& s) const {
  std::fprintf(stderr, "embodied %s: %s\n", command_.c_str(), s.message());
  return 2;
}

}  // namespace ep::cli
