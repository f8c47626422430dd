#include "tools/embodied/bench/default_model.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <vector>

#include "tools/embodied/bench/process.h"

namespace ep::cli {

namespace fs = std::filesystem;

std::string cache_dir(const std::string& given) {
  if (!given.empty()) return given;
  if (const char* e = std::getenv("EP_CACHE_DIR"); e && *e) return e;
  if (const char* e = std::getenv("XDG_CACHE_HOME"); e && *e) return std::string(e) + "/embodied-perceptron";
  if (const char* e = std::getenv("HOME"); e && *e) return std::string(e) + "/.cache/embodied-perceptron";
  return ".embodied-cache";
}

Status ensure_default_model(const std::string& dir, const DefaultModel& which, std::string* model, std::string* checkpoint) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Status::error(StatusCode::kIoError, "cannot create the cache directory '%s'", dir.c_str());
  const std::string base = dir + "/" + which.width + "-" + which.kind + "-seed1";
  *model = base + ".epm";
  *checkpoint = base + ".pth";
  if (fs::exists(*model) && fs::exists(*checkpoint)) return Status::ok();
  const std::string tools = source_dir() + "/tools";
  const std::string tmp = base + ".tmp" + std::to_string(::getpid());
  EP_RETURN_IF_ERROR(run_checked({"/usr/bin/python3", tools + "/make_random_checkpoint.py", "--kind", which.kind, "--width",
                                  which.width, "--seed", "1", "--out", tmp + ".pth"},
                                 "tools/make_random_checkpoint.py"));
  std::vector<std::string> convert = {"/usr/bin/python3", tools + "/convert_checkpoint.py", "--kind", which.kind,
                                      "--checkpoint", tmp + ".pth", "--out", tmp + ".epm"};
  if (!which.vocab.empty()) convert.insert(convert.end(), {"--vocab", which.vocab});
  EP_RETURN_IF_ERROR(run_checked(convert, "tools/convert_checkpoint.py"));
  fs::rename(tmp + ".pth", *checkpoint, ec);  // atomic: concurrent benches see whole files
  if (!ec) fs::rename(tmp + ".epm", *model, ec);
  if (ec) return Status::error(StatusCode::kIoError, "cannot move the generated model into '%s'", dir.c_str());
  return Status::ok();
}

}  // namespace ep::cli
