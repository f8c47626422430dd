// Where `embodied run --out` sends its JSON lines: nowhere (""), stdout ("-"), a file, or a
// stream to any number of clients ("unix:PATH", "tcp:HOST:PORT": service/line_broadcaster.h,
// which never lets a slow client slow the loop). One line per answer, flushed as it is written.
#pragma once

#include <cstdio>
#include <memory>
#include <string>
#include <string_view>

#include "embodied/core/status.h"
#include "embodied/service/line_broadcaster.h"

namespace ep::cli {

class AnswerSink {
 public:
  AnswerSink() = default;
  AnswerSink(const AnswerSink&) = delete;
  AnswerSink& operator=(const AnswerSink&) = delete;
  ~AnswerSink() { close(); }

  Status open(const std::string& out);
  bool enabled() const { return file_ || stream_; }
  // One answer line (with its '\n'). A stream refuses a line longer than half its ring (said
  // once on stderr, counted by the stream); the loop goes on.
  Status write(std::string_view line);
  // A stream first sends what its clients can take within two seconds (SIGTERM: the last
  // answers reach the clients that read).
  void close();

 private:
  std::FILE* file_ = nullptr;
  bool own_file_ = false;
  std::unique_ptr<service::LineBroadcaster> stream_;
  bool warned_ = false;
};

}  // namespace ep::cli
