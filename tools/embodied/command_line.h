// How every `embodied` subcommand reads its command line: one CLI11 app per subcommand, named
// "embodied <command>", whose options are registered by the option structs of each concern
// (session_options.h, run_options.h, bench/bench_options.h: an `add_options(CommandLine&, X&)`
// per struct). Adding an option is one local edit: a member in its struct and one line in that
// struct's add_options; the help text, the type and range checks and the --config key come with
// it.
//
// Values are checked as they are read (counts, choices); the help shows every option with its
// default; a refusal is one line "embodied <command>: <reason>" on stderr and exit status 2.
#pragma once

#include <CLI/CLI.hpp>

#include <optional>
#include <string>
#include <vector>

#include "embodied/core/status.h"

namespace ep::cli {

// Whole decimal numbers only ("12", not "1.5", "-1" or "0x10"): a count of 0 .. 2^32 - 1, and a
// positive one (1 .. 2^32 - 1). Refusals read "--every: '0' is not a positive count".
const CLI::Validator& count_check();
const CLI::Validator& positive_count_check();
// One of `choices`: "--mode: 'sideways' is not continuous or multiview".
CLI::Validator choice_check(std::vector<std::string> choices);
// "a|b|c", the type shown in the help for a choice.
std::string choices_text(const std::vector<std::string>& choices);

class CommandLine {
 public:
  // `command` is the subcommand's name ("run"); `description` heads its --help.
  CommandLine(std::string command, std::string description);

  CLI::App& app() { return app_; }
  const std::string& command() const { return command_; }

  // Declares `a` and `b` mutually exclusive (shown in the help); giving both is refused with
  // "A and B <reason>".
  void exclusive(CLI::Option* a, CLI::Option* b, std::string reason);

  // Takes `--config FILE`: the same options in a file (docs/config-file.md: TOML-style
  // `key = value` lines, the keys being the long option names without the dashes). Options on
  // the command line win over the file's; an unknown key is refused with its name.
  void allow_config_file();

  // Parses argv (argv[0] is the subcommand's name). Returns the exit code when the command is
  // done (0 after --help, printed on stdout; 2 after a refusal, said on stderr), or nothing when
  // it should go on and run.
  std::optional<int> parse(int argc, char** argv);

  // A refusal found after parsing (options that only make sense together): the one line on
  // stderr; returns the exit code 2.
  int refuse(const Status& s) const;

 private:
  std::string explain(const CLI::ParseError& e) const;

  struct Exclusion {
    std::string a, b, reason;
  };
  std::string command_;
  CLI::App app_;
  std::vector<Exclusion> exclusions_;
};

}  // namespace ep::cli
