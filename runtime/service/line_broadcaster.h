// Streams text lines (the capture loop's JSON answers) to any number of clients of a Unix or
// TCP socket, without ever making the producer wait for a client.
//
//   auto out = LineBroadcaster::listen("unix:/run/embodied/answers.sock", {});
//   out->publish(line);          // from the capture loop: copies the line, returns at once
//
// Lines go into one ring of bytes (sized at listen(), nothing allocated afterwards); a sender
// thread writes each client's unsent lines with non-blocking sends. A client that falls so far
// behind that the ring overwrites lines it has not received loses whole lines (counted per
// client; a line is never cut); a client that loses more than `max_dropped_lines`, or makes no
// progress for `stall_timeout` while lines wait, or whose half-sent line would be overwritten,
// is disconnected. Clients connect and leave at any time; a client whose connection completed
// before a publish() receives that line and every later one. Thread-safety: publish() from one thread; stats() from any.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "embodied/core/status.h"

namespace ep::service {

struct BroadcastOptions {
  size_t ring_bytes = 8u << 20;     // lines kept for clients that read slower than the loop
  uint32_t max_lines = 1u << 16;    // lines the ring indexes at most
  uint32_t max_clients = 8;         // more are accepted and closed at once (counted)
  uint32_t max_dropped_lines = 64;  // a client that lost more lines than this is disconnected
  std::chrono::milliseconds stall_timeout{10000};  // no progress while lines wait: disconnected
  uint32_t socket_send_bytes = 0;   // the kernel's send buffer per client (SO_SNDBUF); 0: the system's
};

// "unix:PATH" or "tcp:HOST:PORT" (HOST a name or address, [v6] in brackets; PORT 0 = any), with
// optional "?ring=BYTES&clients=N&max_dropped=N&sndbuf=BYTES" overriding the options.
struct BroadcastEndpoint {
  enum class Kind : uint8_t { kUnix, kTcp } kind = Kind::kUnix;
  std::string path;         // unix
  std::string host, port;   // tcp
  BroadcastOptions options;
};
Expected<BroadcastEndpoint> parse_broadcast_endpoint(const std::string& uri, const BroadcastOptions& defaults = {});
bool is_broadcast_uri(std::string_view uri);  // starts with unix: or tcp:

struct BroadcastStats {
  uint64_t lines_published = 0;
  uint64_t lines_too_long = 0;       // longer than half the ring: sent to nobody
  uint32_t clients_connected = 0;    // now
  uint64_t clients_accepted = 0;     // ever
  uint64_t clients_refused = 0;      // over max_clients
  uint64_t clients_disconnected = 0; // by us, for falling behind or stalling
  uint64_t lines_dropped = 0;        // summed over every client, connected or gone
};

class LineBroadcaster {
 public:
  static Expected<std::unique_ptr<LineBroadcaster>> listen(const BroadcastEndpoint& endpoint);
  ~LineBroadcaster();  // close(0)
  LineBroadcaster(const LineBroadcaster&) = delete;
  LineBroadcaster& operator=(const LineBroadcaster&) = delete;

  // Appends one line (a '\n' is added when missing). Never blocks on a client: at most on the
  // sender thread's copy of one bounded chunk into a socket.
  Status publish(std::string_view line);
  // Sends what connected clients can take within `flush_timeout`, then closes every socket
  // (and removes a Unix socket's file). Idempotent.
  void close(std::chrono::milliseconds flush_timeout);

  BroadcastStats stats() const;
  std::string address() const;  // "unix:PATH" or "tcp:HOST:PORT" with the bound port

  struct Impl;

 private:
  explicit LineBroadcaster(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ep::service
