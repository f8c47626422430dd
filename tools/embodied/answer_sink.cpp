#include "tools/embodied/answer_sink.h"

#include <cerrno>
#include <chrono>
#include <cstring>

namespace ep::cli {

Status AnswerSink::open(const std::string& out) {
  close();
  if (out.empty()) return Status::ok();
  if (service::is_broadcast_uri(out)) {
    EP_ASSIGN_OR_RETURN(service::BroadcastEndpoint e, service::parse_broadcast_endpoint(out));
    EP_ASSIGN_OR_RETURN(stream_, service::LineBroadcaster::listen(e));
    std::fprintf(stderr, "embodied run: answers stream on %s\n", stream_->address().c_str());
    return Status::ok();
  }
  file_ = out == "-" ? stdout : std::fopen(out.c_str(), "w");
  if (!file_) return Status::error(StatusCode::kIoError, "cannot write '%s': %s", out.c_str(), std::strerror(errno));
  own_file_ = out != "-";
  return Status::ok();
}

Status AnswerSink::write(std::string_view line) {
  if (stream_) {
    Status s = stream_->publish(line);
    if (s.code() == StatusCode::kCapacityExceeded) {
      if (!warned_) std::fprintf(stderr, "embodied run: %s (such lines are not streamed)\n", s.message());
      warned_ = true;
      return Status::ok();
    }
    return s;
  }
  if (!file_) return Status::ok();
  if (std::fwrite(line.data(), 1, line.size(), file_) != line.size() || std::fflush(file_) != 0) {
    return Status(StatusCode::kIoError, "writing the answer failed");
  }
  return Status::ok();
}

void AnswerSink::close() {
  if (stream_) {
    stream_->close(std::chrono::milliseconds(2000));
    const service::BroadcastStats s = stream_->stats();
    if (s.lines_dropped || s.clients_disconnected) {
      std::fprintf(stderr, "embodied run: stream: %llu client(s) cut off, %llu line(s) lost by slow clients\n",
                   static_cast<unsigned long long>(s.clients_disconnected),
                   static_cast<unsigned long long>(s.lines_dropped));
    }
    stream_.reset();
  }
  if (own_file_ && file_) std::fclose(file_);
  file_ = nullptr;
  own_file_ = false;
}

}  // namespace ep::cli
