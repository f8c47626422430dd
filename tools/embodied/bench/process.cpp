#include "tools/embodied/bench/process.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>

#include "tools/embodied/installed_data.h"

extern char** environ;

namespace ep::cli {

std::string source_dir() {
  if (const char* e = std::getenv("EP_SOURCE_DIR"); e && *e) return e;
#ifdef EP_PROJECT_SOURCE_DIR
  return EP_PROJECT_SOURCE_DIR;
#else
  // Installed: share/embodied-perceptron holds tools/ and models/ as the source tree does.
  const std::string installed = installed_data_dir();
  return installed.empty() ? "." : installed;
#endif
}

Expected<int> run_process(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, STDERR_FILENO, STDOUT_FILENO);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return Status::error(StatusCode::kIoError, "cannot start '%s': %s", argv[0], std::strerror(rc));
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return Status::error(StatusCode::kIoError, "waiting for '%s' failed", argv[0]);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

Status run_checked(const std::vector<std::string>& args, const char* what) {
  EP_ASSIGN_OR_RETURN(int rc, run_process(args));
  if (rc != 0) return Status::error(StatusCode::kInternal, "%s failed (exit status %d)", what, rc);
  return Status::ok();
}

}  // namespace ep::cli
