#include "embodied/service/line_broadcaster.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "embodied/core/alloc_stats.h"
#include "embodied/core/log.h"

namespace ep::service {
namespace {

using Clock = std::chrono::steady_clock;
constexpr size_t kSendChunk = 64 << 10;  // bytes per send() while the ring is locked

Status errno_status(StatusCode code, const char* what, const std::string& where) {
  return Status::error(code, "%s '%s': %s", what, where.c_str(), std::strerror(errno));
}

bool parse_count(const std::string& s, uint64_t max, uint64_t* out) {
  if (s.empty() || s.size() > 19 || s.find_first_not_of("0123456789") != std::string::npos) return false;
  const uint64_t v = std::strtoull(s.c_str(), nullptr, 10);
  if (v == 0 || v > max) return false;
  *out = v;
  return true;
}

Expected<int> listen_unix(const std::string& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof addr.sun_path)
    return Status::error(StatusCode::kInvalidArgument, "unix socket path '%s' must have 1 to %zu bytes", path.c_str(),
                         sizeof addr.sun_path - 1);
  std::memcpy(addr.sun_path, path.c_str(), path.size());
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode))
      return Status::error(StatusCode::kInvalidArgument, "'%s' exists and is not a socket", path.c_str());
    // A socket file left by a process that ended: nobody accepts on it any more.
    const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    const bool served = probe >= 0 && ::connect(probe, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
    if (probe >= 0) ::close(probe);
    if (served) return Status::error(StatusCode::kUnavailable, "another process serves '%s'", path.c_str());
    ::unlink(path.c_str());
  }
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return errno_status(StatusCode::kIoError, "socket for", path);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd, 16) != 0) {
    const Status s = errno_status(StatusCode::kIoError, "cannot listen on", path);
    ::close(fd);
    return s;
  }
  return fd;
}

Expected<int> listen_tcp(const std::string& host, const std::string& port) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const std::string where = host + ":" + port;
  if (const int e = ::getaddrinfo(host.empty() ? nullptr : host.c_str(), port.c_str(), &hints, &found); e != 0)
    return Status::error(StatusCode::kInvalidArgument, "tcp address '%s': %s", where.c_str(), ::gai_strerror(e));
  Status last(StatusCode::kIoError, "no address to listen on");
  int fd = -1;
  for (addrinfo* a = found; a && fd < 0; a = a->ai_next) {
    fd = ::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) continue;
    const int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(fd, a->ai_addr, a->ai_addrlen) != 0 || ::listen(fd, 16) != 0) {
      last = errno_status(StatusCode::kIoError, "cannot listen on", where);
      ::close(fd);
      fd = -1;
    }
  }
  ::freeaddrinfo(found);
  if (fd < 0) return last;
  return fd;
}

}  // namespace

bool is_broadcast_uri(std::string_view uri) { return uri.starts_with("unix:") || uri.starts_with("tcp:"); }

Expected<BroadcastEndpoint> parse_broadcast_endpoint(const std::string& uri, const BroadcastOptions& defaults) {
  BroadcastEndpoint e;
  e.options = defaults;
  std::string rest, query;
  if (uri.starts_with("unix:")) {
    e.kind = BroadcastEndpoint::Kind::kUnix;
    rest = uri.substr(5);
  } else if (uri.starts_with("tcp:")) {
    e.kind = BroadcastEndpoint::Kind::kTcp;
    rest = uri.substr(4);
  } else {
    return Status::error(StatusCode::kInvalidArgument, "'%s': a stream is unix:PATH or tcp:HOST:PORT", uri.c_str());
  }
  if (const size_t q = rest.find('?'); q != std::string::npos) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  if (e.kind == BroadcastEndpoint::Kind::kUnix) {
    e.path = rest;
    if (e.path.empty()) return Status::error(StatusCode::kInvalidArgument, "'%s': unix: needs a path", uri.c_str());
  } else {
    const size_t colon = rest.rfind(':');
    if (colon == std::string::npos)
      return Status::error(StatusCode::kInvalidArgument, "'%s': tcp: needs HOST:PORT", uri.c_str());
    e.host = rest.substr(0, colon);
    e.port = rest.substr(colon + 1);
    if (e.host.size() >= 2 && e.host.front() == '[' && e.host.back() == ']') e.host = e.host.substr(1, e.host.size() - 2);
    uint64_t port = 0;
    if (e.port != "0" && !parse_count(e.port, 65535, &port))
      return Status::error(StatusCode::kInvalidArgument, "'%s': port '%s' is not 0..65535", uri.c_str(), e.port.c_str());
  }
  size_t at = 0;
  while (at < query.size()) {
    const size_t amp = std::min(query.find('&', at), query.size());
    const std::string kv = query.substr(at, amp - at);
    at = amp + 1;
    const size_t eq = kv.find('=');
    const std::string k = kv.substr(0, eq), v = eq == std::string::npos ? "" : kv.substr(eq + 1);
    uint64_t n = 0;
    if (k == "ring" && parse_count(v, 1ull << 32, &n) && n >= 4096) e.options.ring_bytes = size_t(n);
    else if (k == "clients" && parse_count(v, 1024, &n)) e.options.max_clients = uint32_t(n);
    else if (k == "max_dropped" && parse_count(v, 1u << 30, &n)) e.options.max_dropped_lines = uint32_t(n);
    else if (k == "sndbuf" && parse_count(v, 1u << 30, &n)) e.options.socket_send_bytes = uint32_t(n);
    else
      return Status::error(StatusCode::kInvalidArgument,
                           "'%s': '%s' is not ring=BYTES (>= 4096), clients=N (1..1024), max_dropped=N or sndbuf=BYTES",
                           uri.c_str(), kv.c_str());
  }
  return e;
}

struct LineBroadcaster::Impl {
  struct LineRef {
    uint64_t start = 0;  // absolute byte position (ring index = start % ring size)
    uint32_t bytes = 0;
  };
  struct Client {
    int fd = -1;
    uint64_t next_line = 0;  // sequence number of the next line to send
    uint32_t offset = 0;     // bytes of that line already sent
    uint64_t dropped = 0;
    bool evict = false;      // set by publish(): the sender closes it
    const char* reason = "";
    Clock::time_point last_progress;
  };

  BroadcastEndpoint endpoint;
  std::string address;
  int listen_fd = -1, wake_fd = -1;
  std::vector<uint8_t> ring;
  std::vector<LineRef> lines;
  std::vector<Client> clients;
  std::vector<pollfd> polls;  // sized at listen: 2 + max_clients
  uint64_t head = 0;          // absolute byte position of the next write
  uint64_t first_line = 0, next_seq = 0;  // lines [first_line, next_seq) are in the ring
  BroadcastStats stats;
  mutable std::mutex mutex;
  std::thread sender;
  std::atomic<bool> stop{false};
  bool closed = false;

  bool pending(const Client& c) const { return c.fd >= 0 && c.next_line < next_seq; }

  void disconnect(Client& c, const char* reason, bool ours) {
    if (ours) {
      ++stats.clients_disconnected;
      EP_LOG_WARNING("stream %s: a client was disconnected (%s) after losing %llu line(s)", address.c_str(), reason,
                     static_cast<unsigned long long>(c.dropped));
    }
    ::close(c.fd);
    c = Client{};
    --stats.clients_connected;
  }

  // Sends what the socket takes now; false when the client is gone.
  bool flush(Client& c, Clock::time_point now) {
    while (c.next_line < next_seq) {
      const LineRef& l = lines[c.next_line % lines.size()];
      const uint64_t from = l.start + c.offset;
      const size_t at = size_t(from % ring.size());
      const size_t n = std::min({size_t(l.bytes - c.offset), ring.size() - at, kSendChunk});
      const ssize_t sent = ::send(c.fd, ring.data() + at, n, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (sent < 0) {
        if (errno == EINTR) continue;
        return errno == EAGAIN || errno == EWOULDBLOCK;
      }
      c.offset += uint32_t(sent);
      c.last_progress = now;
      if (c.offset == l.bytes) {
        ++c.next_line;
        c.offset = 0;
      }
    }
    return true;
  }

  void accept_clients(Clock::time_point now) {
    for (;;) {
      const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) return;
      auto free_slot = std::find_if(clients.begin(), clients.end(), [](const Client& c) { return c.fd < 0; });
      if (free_slot == clients.end()) {
        ++stats.clients_refused;
        ::close(fd);
        continue;
      }
      if (endpoint.kind == BroadcastEndpoint::Kind::kTcp) {
        const int one = 1;
        ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      }
      if (const int bytes = int(endpoint.options.socket_send_bytes); bytes > 0) {
        ::setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &bytes, sizeof bytes);
      }
      *free_slot = Client{};
      free_slot->fd = fd;
      free_slot->next_line = next_seq;
      free_slot->last_progress = now;
      ++stats.clients_accepted;
      ++stats.clients_connected;
    }
  }

  void run() {
    alloc::register_project_thread();
    char scratch[256];
    while (!stop.load()) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        polls.clear();
        polls.push_back({listen_fd, POLLIN, 0});
        polls.push_back({wake_fd, POLLIN, 0});
        for (const Client& c : clients)
          polls.push_back({c.fd, short(c.fd < 0 ? 0 : POLLIN | (pending(c) ? POLLOUT : 0)), 0});
      }
      ::poll(polls.data(), polls.size(), 100);
      const Clock::time_point now = Clock::now();
      std::lock_guard<std::mutex> lock(mutex);
      if (polls[1].revents & POLLIN) {
        uint64_t v;
        [[maybe_unused]] ssize_t r = ::read(wake_fd, &v, sizeof v);
      }
      if (polls[0].revents & POLLIN) accept_clients(now);
      for (size_t i = 0; i < clients.size(); ++i) {
        Client& c = clients[i];
        if (c.fd < 0) continue;
        if (c.evict) {
          disconnect(c, c.reason, true);
          continue;
        }
        const short ev = polls[2 + i].fd == c.fd ? polls[2 + i].revents : 0;
        if (ev & POLLIN) {  // clients have nothing to say: read and drop; 0 bytes = it left
          const ssize_t r = ::recv(c.fd, scratch, sizeof scratch, MSG_DONTWAIT);
          if (r == 0 || (r < 0 && errno != EAGAIN && errno != EINTR)) {
            disconnect(c, "left", false);
            continue;
          }
        }
        if (ev & (POLLERR | POLLHUP | POLLNVAL)) {
          disconnect(c, "left", false);
          continue;
        }
        if (!pending(c)) {
          c.last_progress = now;
          continue;
        }
        if (!flush(c, now)) {
          disconnect(c, "left", false);
        } else if (pending(c) && now - c.last_progress > endpoint.options.stall_timeout) {
          disconnect(c, "stalled", true);
        }
      }
    }
  }
};

Expected<std::unique_ptr<LineBroadcaster>> LineBroadcaster::listen(const BroadcastEndpoint& endpoint) {
  const BroadcastOptions& o = endpoint.options;
  if (o.ring_bytes < 4096 || !o.max_lines || !o.max_clients)
    return Status(StatusCode::kInvalidArgument, "stream: ring, lines and clients must be positive (ring >= 4096)");
  auto impl = std::make_unique<Impl>();
  impl->endpoint = endpoint;
  impl->ring.resize(o.ring_bytes);
  impl->lines.resize(o.max_lines);
  impl->clients.resize(o.max_clients);
  impl->polls.reserve(2 + o.max_clients);
  if (endpoint.kind == BroadcastEndpoint::Kind::kUnix) {
    EP_ASSIGN_OR_RETURN(impl->listen_fd, listen_unix(endpoint.path));
    impl->address = "unix:" + endpoint.path;
  } else {
    EP_ASSIGN_OR_RETURN(impl->listen_fd, listen_tcp(endpoint.host, endpoint.port));
    sockaddr_storage ss{};
    socklen_t len = sizeof ss;
    ::getsockname(impl->listen_fd, reinterpret_cast<sockaddr*>(&ss), &len);
    const int port = ss.ss_family == AF_INET6 ? ntohs(reinterpret_cast<sockaddr_in6*>(&ss)->sin6_port)
                                              : ntohs(reinterpret_cast<sockaddr_in*>(&ss)->sin_port);
    const bool v6 = endpoint.host.find(':') != std::string::npos;
    impl->address = "tcp:" + (v6 ? "[" + endpoint.host + "]" : endpoint.host) + ":" + std::to_string(port);
  }
  impl->wake_fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (impl->wake_fd < 0) {
    ::close(impl->listen_fd);
    return Status::error(StatusCode::kIoError, "stream: eventfd: %s", std::strerror(errno));
  }
  Impl* raw = impl.get();
  impl->sender = std::thread([raw] { raw->run(); });
  return std::unique_ptr<LineBroadcaster>(new LineBroadcaster(std::move(impl)));
}

LineBroadcaster::LineBroadcaster(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LineBroadcaster::~LineBroadcaster() { close(std::chrono::milliseconds(0)); }

Status LineBroadcaster::publish(std::string_view line) {
  Impl& m = *impl_;
  const bool add_newline = line.empty() || line.back() != '\n';
  const uint64_t bytes = line.size() + (add_newline ? 1 : 0);
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    if (m.closed) return Status(StatusCode::kFailedPrecondition, "stream: publish() after close()");
    // A client whose connection completed before this line receives it, whether or not the
    // sender thread has come round to accepting it yet.
    m.accept_clients(Clock::now());
    ++m.stats.lines_published;
    if (bytes > m.ring.size() / 2) {
      ++m.stats.lines_too_long;
      return Status::error(StatusCode::kCapacityExceeded, "stream %s: a %llu-byte line exceeds half the %zu-byte ring",
                           m.address.c_str(), static_cast<unsigned long long>(bytes), m.ring.size());
    }
    // Make room: the oldest lines leave the ring; clients that had not received them lose them.
    while (m.first_line < m.next_seq &&
           (m.head + bytes - m.lines[m.first_line % m.lines.size()].start > m.ring.size() ||
            m.next_seq - m.first_line >= m.lines.size())) {
      ++m.first_line;
    }
    for (Impl::Client& c : m.clients) {
      if (c.fd < 0 || c.evict || c.next_line >= m.first_line) continue;
      const uint64_t lost = m.first_line - c.next_line;
      c.dropped += lost;
      m.stats.lines_dropped += lost;
      if (c.offset > 0) {  // a line is never cut: the client goes, it would get no whole line
        c.evict = true, c.reason = "its half-sent line left the ring";
        continue;
      }
      c.next_line = m.first_line;
      if (c.dropped > m.endpoint.options.max_dropped_lines) c.evict = true, c.reason = "fell behind";
    }
    const size_t at = size_t(m.head % m.ring.size());
    const size_t first = std::min(line.size(), m.ring.size() - at);
    std::memcpy(m.ring.data() + at, line.data(), first);
    std::memcpy(m.ring.data(), line.data() + first, line.size() - first);
    if (add_newline) m.ring[(m.head + line.size()) % m.ring.size()] = '\n';
    m.lines[m.next_seq % m.lines.size()] = {m.head, uint32_t(bytes)};
    ++m.next_seq;
    m.head += bytes;
  }
  const uint64_t one = 1;
  [[maybe_unused]] ssize_t w = ::write(m.wake_fd, &one, sizeof one);
  return Status::ok();
}

void LineBroadcaster::close(std::chrono::milliseconds flush_timeout) {
  Impl& m = *impl_;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    if (m.closed) return;
    m.closed = true;
  }
  const Clock::time_point deadline = Clock::now() + flush_timeout;
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(m.mutex);
      const bool done = std::none_of(m.clients.begin(), m.clients.end(),
                                     [&](const Impl::Client& c) { return m.pending(c) && !c.evict; });
      if (done || Clock::now() >= deadline) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));  // the sender flushes meanwhile
  }
  m.stop = true;
  const uint64_t one = 1;
  [[maybe_unused]] ssize_t w = ::write(m.wake_fd, &one, sizeof one);
  if (m.sender.joinable()) m.sender.join();
  for (Impl::Client& c : m.clients)
    if (c.fd >= 0) ::close(c.fd), c.fd = -1;
  ::close(m.listen_fd);
  ::close(m.wake_fd);
  if (m.endpoint.kind == BroadcastEndpoint::Kind::kUnix) ::unlink(m.endpoint.path.c_str());
}

BroadcastStats LineBroadcaster::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stats;
}

std::string LineBroadcaster::address() const { return impl_->address; }

}  // namespace ep::service
