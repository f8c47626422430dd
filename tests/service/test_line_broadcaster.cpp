// service/LineBroadcaster: every line in order to a client that reads, a stalled client cut
// off with a count while the producer never waits, clients coming and going, the endpoints'
// rules, and no allocation per published line.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <netdb.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/service/line_broadcaster.h"

namespace ep::service {
namespace {

using namespace std::chrono_literals;

std::string temp_socket(const char* tag) {
  return (std::filesystem::temp_directory_path() /
          ("ep_" + std::string(tag) + "_" + std::to_string(::getpid()) + ".sock"))
      .string();
}

// Waits for a condition another thread makes true (a handshake with a deadline, not a sleep).
bool wait_for(const std::function<bool()>& done, std::chrono::milliseconds limit = 20s) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::yield();
  }
  return true;
}

int connect_unix(const std::string& path, int rcvbuf = 0) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (rcvbuf) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::snprintf(a.sun_path, sizeof a.sun_path, "%s", path.c_str());
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

int connect_tcp(const std::string& host, const std::string& port) {
  addrinfo hints{}, *found = nullptr;
  hints.ai_socktype = SOCK_STREAM;
  if (::getaddrinfo(host.c_str(), port.c_str(), &hints, &found) != 0) return -1;
  const int fd = ::socket(found->ai_family, SOCK_STREAM | SOCK_CLOEXEC, 0);
  const bool ok = ::connect(fd, found->ai_addr, found->ai_addrlen) == 0;
  ::freeaddrinfo(found);
  if (!ok) ::close(fd);
  return ok ? fd : -1;
}

// Reads lines from `fd` until EOF or `want` lines, calling `on_line` for each.
void read_lines(int fd, size_t want, const std::function<void(const std::string&)>& on_line) {
  std::string pending;
  char buf[8192];
  size_t got = 0;
  while (got < want) {
    const ssize_t r = ::recv(fd, buf, sizeof buf, 0);
    if (r <= 0) return;
    pending.append(buf, size_t(r));
    size_t nl;
    while ((nl = pending.find('\n')) != std::string::npos) {
      on_line(pending.substr(0, nl));
      pending.erase(0, nl + 1);
      ++got;
    }
  }
}

std::string numbered_line(size_t i, size_t bytes) {
  std::string s = "{\"line\": " + std::to_string(i) + ", \"pad\": \"";
  s.append(bytes > s.size() + 2 ? bytes - s.size() - 2 : 0, char('a' + i % 26));
  return s + "\"}";
}

TEST(LineBroadcaster, EndpointsParseOrAreRefusedWithTheReason) {
  auto u = parse_broadcast_endpoint("unix:/run/x.sock?ring=65536&clients=3&max_dropped=5");
  ASSERT_TRUE(u.has_value()) << u.status().message();
  EXPECT_EQ(u->kind, BroadcastEndpoint::Kind::kUnix);
  EXPECT_EQ(u->path, "/run/x.sock");
  EXPECT_EQ(u->options.ring_bytes, 65536u);
  EXPECT_EQ(u->options.max_clients, 3u);
  EXPECT_EQ(u->options.max_dropped_lines, 5u);
  auto t = parse_broadcast_endpoint("tcp:[::1]:9000");
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(t->host, "::1");
  EXPECT_EQ(t->port, "9000");
  for (const char* bad : {"unix:", "tcp:localhost", "tcp:host:70000", "tcp:host:x", "unix:/a?ring=12", "unix:/a?speed=1",
                          "file:/a"}) {
    auto e = parse_broadcast_endpoint(bad);
    EXPECT_EQ(e.status().code(), StatusCode::kInvalidArgument) << bad;
  }
  EXPECT_TRUE(is_broadcast_uri("tcp:0.0.0.0:1"));
  EXPECT_FALSE(is_broadcast_uri("answers.jsonl"));
}

// The case: one client reads, one never does. The producer never waits on either
// (were it to block, this test would hang), the reader receives every line in order, and the
// stalled client is cut off with its lost lines counted.
TEST(LineBroadcaster, AReadingClientGetsEveryLineAndAStalledOneIsDroppedWithACount) {
  const std::string path = temp_socket("stream_two");
  auto ep = parse_broadcast_endpoint("unix:" + path + "?ring=65536&max_dropped=8");
  ASSERT_TRUE(ep.has_value());
  auto b = LineBroadcaster::listen(*ep);
  ASSERT_TRUE(b.has_value()) << b.status().message();
  const int stalled = connect_unix(path, 4096);
  const int reader = connect_unix(path);
  ASSERT_GE(stalled, 0);
  ASSERT_GE(reader, 0);
  ASSERT_TRUE(wait_for([&] { return (*b)->stats().clients_connected == 2; }));

  constexpr size_t kLines = 3000, kBytes = 700;  // ~2 MB through a 64 KiB ring
  std::atomic<size_t> received{0};
  std::vector<std::string> lines;
  lines.reserve(kLines);
  std::thread reading([&] {
    read_lines(reader, kLines, [&](const std::string& l) {
      lines.push_back(l);
      received.fetch_add(1);
    });
  });
  // The capture loop's pace: a reader that keeps up is never more than a few lines behind.
  for (size_t i = 0; i < kLines; ++i) {
    ASSERT_TRUE(wait_for([&] { return received.load() + 32 >= i; })) << "the reader stopped at " << received.load();
    ASSERT_TRUE((*b)->publish(numbered_line(i, kBytes)).is_ok());
  }
  reading.join();
  ASSERT_EQ(lines.size(), kLines);
  for (size_t i = 0; i < kLines; ++i) ASSERT_EQ(lines[i], numbered_line(i, kBytes)) << "line " << i;
  ASSERT_TRUE(wait_for([&] { return (*b)->stats().clients_disconnected == 1; }));
  const BroadcastStats s = (*b)->stats();
  EXPECT_EQ(s.lines_published, kLines);
  EXPECT_GT(s.lines_dropped, 8u);  // all of them the stalled client's
  EXPECT_EQ(s.clients_connected, 1u);
  // What the stalled client did receive is whole lines, in order, with a gap where it was cut.
  std::vector<std::string> partial;
  read_lines(stalled, kLines, [&](const std::string& l) { partial.push_back(l); });
  ASSERT_FALSE(partial.empty());
  for (size_t i = 0; i < partial.size(); ++i) EXPECT_EQ(partial[i], numbered_line(i, kBytes));
  EXPECT_LT(partial.size(), kLines);
  ::close(stalled);
  ::close(reader);
}

TEST(LineBroadcaster, ClientsComeAndGoAndALateOneGetsWhatFollows) {
  const std::string path = temp_socket("stream_late");
  auto b = LineBroadcaster::listen(*parse_broadcast_endpoint("unix:" + path));
  ASSERT_TRUE(b.has_value()) << b.status().message();
  const int first = connect_unix(path);
  ASSERT_TRUE(wait_for([&] { return (*b)->stats().clients_connected == 1; }));
  ASSERT_TRUE((*b)->publish("one").is_ok());
  std::vector<std::string> got;
  read_lines(first, 1, [&](const std::string& l) { got.push_back(l); });
  ::close(first);  // leaves
  ASSERT_TRUE(wait_for([&] { return (*b)->stats().clients_connected == 0; }));
  ASSERT_TRUE((*b)->publish("two").is_ok());
  const int late = connect_unix(path);
  ASSERT_TRUE(wait_for([&] { return (*b)->stats().clients_connected == 1; }));
  ASSERT_TRUE((*b)->publish("three\n").is_ok());
  read_lines(late, 1, [&](const std::string& l) { got.push_back(l); });
  EXPECT_EQ(got, (std::vector<std::string>{"one", "three"}));
  EXPECT_EQ((*b)->stats().clients_accepted, 2u);
  EXPECT_EQ((*b)->stats().clients_disconnected, 0u);  // leaving is not being cut off
  ::close(late);
}

TEST(LineBroadcaster, TcpOnAnyPortAndTheClientCapRefusesTheRest) {
  auto ep = parse_broadcast_endpoint("tcp:127.0.0.1:0?clients=1");
  ASSERT_TRUE(ep.has_value());
  auto b = LineBroadcaster::listen(*ep);
  ASSERT_TRUE(b.has_value()) << b.status().message();
  const std::string addr = (*b)->address();
  ASSERT_TRUE(addr.starts_with("tcp:127.0.0.1:")) << addr;
  const std::string port = addr.substr(addr.rfind(':') + 1);
  const int c = connect_tcp("127.0.0.1", port);
  ASSERT_GE(c, 0);
  ASSERT_TRUE(wait_for([&] { return (*b)->stats().clients_connected == 1; }));
  const int extra = connect_tcp("127.0.0.1", port);
  ASSERT_TRUE(wait_for([&] { return (*b)->stats().clients_refused == 1; }));
  ASSERT_TRUE((*b)->publish("hello").is_ok());
  std::vector<std::string> got;
  read_lines(c, 1, [&](const std::string& l) { got.push_back(l); });
  EXPECT_EQ(got, std::vector<std::string>{"hello"});
  ::close(c);
  if (extra >= 0) ::close(extra);
}

TEST(LineBroadcaster, CloseFlushesWhatIsPendingThenEndsTheStream) {
  const std::string path = temp_socket("stream_close");
  auto b = LineBroadcaster::listen(*parse_broadcast_endpoint("unix:" + path));
  ASSERT_TRUE(b.has_value());
  const int c = connect_unix(path);
  ASSERT_TRUE(wait_for([&] { return (*b)->stats().clients_connected == 1; }));
  for (size_t i = 0; i < 200; ++i) ASSERT_TRUE((*b)->publish(numbered_line(i, 500)).is_ok());
  std::vector<std::string> got;
  std::thread reading([&] { read_lines(c, 1000, [&](const std::string& l) { got.push_back(l); }); });
  (*b)->close(5000ms);
  reading.join();  // ends at EOF
  ASSERT_EQ(got.size(), 200u);
  EXPECT_EQ(got.back(), numbered_line(199, 500));
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_EQ((*b)->publish("late").code(), StatusCode::kFailedPrecondition);
  ::close(c);
}

TEST(LineBroadcaster, BadLinesAndBadPathsAreRefusedAndTheStreamGoesOn) {
  const std::string path = temp_socket("stream_bad");
  auto b = LineBroadcaster::listen(*parse_broadcast_endpoint("unix:" + path + "?ring=8192"));
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ((*b)->publish(std::string(5000, 'x')).code(), StatusCode::kCapacityExceeded);
  EXPECT_TRUE((*b)->publish("fits").is_ok());
  EXPECT_EQ((*b)->stats().lines_too_long, 1u);
  // The same path while it is served; a regular file; a stale socket file is taken over.
  EXPECT_EQ(LineBroadcaster::listen(*parse_broadcast_endpoint("unix:" + path)).status().code(),
            StatusCode::kUnavailable);
  const std::string file = temp_socket("stream_file") + ".txt";
  std::ofstream(file) << "not a socket";
  EXPECT_EQ(LineBroadcaster::listen(*parse_broadcast_endpoint("unix:" + file)).status().code(),
            StatusCode::kInvalidArgument);
  std::filesystem::remove(file);
  const std::string stale = temp_socket("stream_stale");
  {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::snprintf(a.sun_path, sizeof a.sun_path, "%s", stale.c_str());
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    ::close(fd);  // bound, never listening: what a crashed process leaves
  }
  auto again = LineBroadcaster::listen(*parse_broadcast_endpoint("unix:" + stale));
  EXPECT_TRUE(again.has_value()) << again.status().message();
}

TEST(LineBroadcaster, PublishingAllocatesNothingAfterStartUp) {
  ASSERT_TRUE(alloc::hooks_installed());
  alloc::register_project_thread();
  const std::string path = temp_socket("stream_alloc");
  auto b = LineBroadcaster::listen(*parse_broadcast_endpoint("unix:" + path + "?ring=65536"));
  ASSERT_TRUE(b.has_value());
  const int c = connect_unix(path);
  ASSERT_TRUE(wait_for([&] { return (*b)->stats().clients_connected == 1; }));
  const std::string line = numbered_line(7, 300);
  std::atomic<size_t> received{0};
  std::thread reading([&] { read_lines(c, 500, [&](const std::string&) { received.fetch_add(1); }); });
  const alloc::Counts before = alloc::snapshot();
  for (size_t i = 0; i < 500; ++i) {
    ASSERT_TRUE(wait_for([&] { return received.load() + 32 >= i; }));
    ASSERT_TRUE((*b)->publish(line).is_ok());
  }
  const alloc::Counts used = alloc::difference(alloc::snapshot(), before);
  reading.join();
  EXPECT_EQ(used.project(), 0u) << "new " << used.project_new << ", malloc " << used.project_malloc;
  ::close(c);
}

}  // namespace
}  // namespace ep::service
