// embodied: the on-robot perception tool (capture loop, model inspection, devices, footprint).
#include <cstdio>
#include <cstring>

#include "embodied/core/alloc_stats.h"
#include "tools/embodied/command.h"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* help;
};

constexpr Command kCommands[] = {
    {"run", ep::cli::cmd_run, "run the perception loop on a source (cameras, recordings, synthetic:)"},
    {"inspect", ep::cli::cmd_inspect, "validate a model file and print its hyper-parameters"},
    {"devices", ep::cli::cmd_devices, "list Vulkan devices and cameras"},
    {"bench", ep::cli::cmd_bench, "footprint benchmark: latency per stage, memory, allocations"},
};

void usage() {
  std::fprintf(stderr, "usage: embodied <command> [options]\n\ncommands:\n");
  for (const Command& c : kCommands) std::fprintf(stderr, "  %-8s %s\n", c.name, c.help);
  std::fprintf(stderr, "\n'embodied <command> --help' describes a command's options.\n");
}

}  // namespace

int main(int argc, char** argv) {
  ep::alloc::register_project_thread();
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    usage();
    return argc < 2 ? 2 : 0;
  }
  for (const Command& c : kCommands) {
    if (!std::strcmp(argv[1], c.name)) return c.run(argc - 1, argv + 1);
  }
  std::fprintf(stderr, "embodied: unknown command '%s'\n", argv[1]);
  usage();
  return 2;
}
