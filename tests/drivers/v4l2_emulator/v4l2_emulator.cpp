// User-space V4L2 capture devices (see v4l2_emulator.h). Written for tests: simple locking
// (one mutex), fixed tables, and exactly the ioctls a capture driver and v4l2-compliance use.
// Like a vb2-based kernel driver, a device may be open many times: formats are shared by all
// files, and the file that allocates buffers owns the queue until it frees them or closes.
#include "v4l2_emulator.h"

#include <dlfcn.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <pthread.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#ifndef V4L2_PIX_FMT_Z16
#define V4L2_PIX_FMT_Z16 v4l2_fourcc('Z', '1', '6', ' ')
#endif

namespace {

// ---------------------------------------------------------------- the real libc functions
// Resolved once per entry point; RTLD_NEXT finds the C library's definition behind ours.
#define REAL(name, type)                                                               \
  using name##_fn = type;                                                              \
  static name##_fn real_##name = reinterpret_cast<name##_fn>(dlsym(RTLD_NEXT, #name))

// ---------------------------------------------------------------- devices
constexpr int kMaxDevices = 8;
constexpr int kMaxBuffers = 32;
constexpr int kMaxFormats = 8;
constexpr int kMaxFiles = 128;  // opens per device; v4l2-compliance holds 100 at once, more get EMFILE
constexpr int kNoOwner = -1;

struct Buffer {
  bool queued = false, done = false;
  uint32_t bytesused = 0, sequence = 0, flags = 0;
  timeval timestamp{};
  size_t offset = 0, span = 0;  // place in the memfd (the mmap offset) and page-rounded size
  uint32_t length = 0;          // as reported: CREATE_BUFS may ask for more than the format needs
};

// One open() of a device. Each has its own socketpair, so poll on any file of the device sees
// the queue's state: every live file's socket holds one byte per buffer ready to dequeue.
struct File {
  int app_fd = -1, peer_fd = -1;  // app_fd < 0: a free slot
  int priority = V4L2_PRIORITY_DEFAULT;
  bool dead = false;  // opened before an unplug: ENODEV for good, even once the device is back
};

// Plain data only: the table is usable before any constructor has run (a preloaded library can
// be called from other libraries' initialisers).
struct Device {
  bool used = false;
  char path[128] = {};
  int minor = 0;
  char card[32] = {};
  uint32_t formats[kMaxFormats] = {};
  int n_formats = 0;
  uint32_t refuse = 0;
  uint32_t width = 640, height = 480, fps = 30, buffers_max = 8;
  uint8_t* jpeg = nullptr;  // malloc'ed
  size_t jpeg_size = 0;
  // Negotiated format.
  uint32_t fourcc = 0, bpl = 0, sizeimage = 0;
  // Open files, and the queue shared by them.
  File files[kMaxFiles];
  int files_end = 0;  // one past the highest slot in use: bounds the fd look-ups
  int owner = kNoOwner;
  int memfd = -1;
  size_t mem_size = 0;
  uint32_t n_buffers = 0;
  Buffer bufs[kMaxBuffers];
  uint32_t queue[kMaxBuffers];
  uint32_t q_head = 0, q_count = 0;
  uint32_t done[kMaxBuffers];
  uint32_t d_head = 0, d_count = 0;
  bool streaming = false;
  uint32_t sequence = 0;
  void* mapped[kMaxBuffers * 4] = {};  // live mmap()s of this device's buffers (REQBUFS 0 is EBUSY)
  timespec next_due{};
  // Faults and counters.
  bool unplugged = false, paused = false;
  long delay_ms = 0, corrupt_next = 0, short_next = 0, ts_offset_us = 0;
  long frames = 0, opens = 0;
};

pthread_mutex_t g_mutex = PTHREAD_MUTEX_INITIALIZER;
constinit Device g_devices[kMaxDevices];  // no dynamic initialiser: usable before constructors run
pthread_once_t g_env_once = PTHREAD_ONCE_INIT;
bool g_thread_started = false;

struct Lock {
  Lock() { pthread_mutex_lock(&g_mutex); }
  ~Lock() { pthread_mutex_unlock(&g_mutex); }
};

uint32_t fourcc_of(const std::string& s) {
  if (s == "YUYV") return V4L2_PIX_FMT_YUYV;
  if (s == "UYVY") return V4L2_PIX_FMT_UYVY;
  if (s == "RGB24" || s == "RGB3") return V4L2_PIX_FMT_RGB24;
  if (s == "BGR24" || s == "BGR3") return V4L2_PIX_FMT_BGR24;
  if (s == "MJPG" || s == "MJPEG") return V4L2_PIX_FMT_MJPEG;
  if (s == "JPEG") return V4L2_PIX_FMT_JPEG;
  if (s == "Z16") return V4L2_PIX_FMT_Z16;
  if (s == "Y16") return V4L2_PIX_FMT_Y16;
  return 0;
}

bool compressed(uint32_t f) { return f == V4L2_PIX_FMT_MJPEG || f == V4L2_PIX_FMT_JPEG; }
uint32_t bytes_per_pixel(uint32_t f) {
  return f == V4L2_PIX_FMT_RGB24 || f == V4L2_PIX_FMT_BGR24 ? 3 : 2;
}

void set_format(Device& d, uint32_t f) {
  d.fourcc = f;
  if (compressed(f)) {
    d.bpl = 0;
    d.sizeimage = d.width * d.height * 2;
  } else {
    d.bpl = d.width * bytes_per_pixel(f);
    d.sizeimage = d.bpl * d.height;
  }
}

Device* find_path(const char* path) {
  if (!path) return nullptr;
  for (Device& d : g_devices)
    if (d.used && std::strcmp(d.path, path) == 0) return &d;
  return nullptr;
}
// The device and file an application fd belongs to (dead files included).
Device* find_fd(int fd, File** file = nullptr) {
  if (fd < 0) return nullptr;
  for (Device& d : g_devices) {
    if (!d.used) continue;
    for (int i = 0; i < d.files_end; ++i)
      if (d.files[i].app_fd == fd) {
        if (file) *file = &d.files[i];
        return &d;
      }
  }
  return nullptr;
}

bool live(const File& f) { return f.app_fd >= 0 && !f.dead; }
int slot_of(const Device& d, const File& f) { return int(&f - d.files); }

void close_real(int fd) {
  REAL(close, int (*)(int));
  if (fd >= 0) real_close(fd);
}

// Readiness bytes: every live file's socket holds one per buffer waiting in the done queue.
void write_ready(int peer_fd, uint32_t n) {
  REAL(write, ssize_t (*)(int, const void*, size_t));
  const char bytes[kMaxBuffers] = {};
  if (peer_fd >= 0 && n > 0) (void)real_write(peer_fd, bytes, n <= kMaxBuffers ? n : kMaxBuffers);
}
void notify_files(Device& d) {
  for (int i = 0; i < d.files_end; ++i)
    if (live(d.files[i])) write_ready(d.files[i].peer_fd, 1);
}
void consume_files(Device& d) {
  char byte;
  for (int i = 0; i < d.files_end; ++i)
    if (live(d.files[i])) (void)recv(d.files[i].app_fd, &byte, 1, MSG_DONTWAIT);
}
void drain_files(Device& d) {
  char sink[64];
  for (int i = 0; i < d.files_end; ++i)
    if (live(d.files[i]))
      while (recv(d.files[i].app_fd, sink, sizeof sink, MSG_DONTWAIT) > 0) {
      }
}

void stop_streaming(Device& d) {
  d.streaming = false;
  d.q_head = d.q_count = d.d_head = d.d_count = 0;
  for (uint32_t i = 0; i < d.n_buffers; ++i) d.bufs[i].queued = d.bufs[i].done = false;
  drain_files(d);
}

// Frees the queue's buffers; the queue has no owner afterwards.
void release_buffers(Device& d) {
  close_real(d.memfd);
  d.memfd = -1;
  d.mem_size = 0;
  d.n_buffers = 0;
  d.q_head = d.q_count = d.d_head = d.d_count = 0;
  for (Buffer& b : d.bufs) b = Buffer{};
  d.owner = kNoOwner;
  drain_files(d);
}

// The owner going away stops the stream and frees the buffers; mappings stay valid (the memfd
// lives on in them), as a kernel driver's orphaned buffers do.
void release_queue(Device& d) {
  stop_streaming(d);
  release_buffers(d);
  for (void*& m : d.mapped) m = nullptr;
}

void close_file(Device& d, File& f) {
  if (d.owner == slot_of(d, f)) release_queue(d);
  close_real(f.peer_fd);
  f = File{};  // the application closes its own end
  while (d.files_end > 0 && d.files[d.files_end - 1].app_fd < 0) --d.files_end;
}

// Device reconfigured or removed: its files are forgotten (their fds become plain sockets).
void forget_files(Device& d) {
  release_queue(d);
  for (File& f : d.files) {
    close_real(f.peer_fd);
    f = File{};
  }
  d.files_end = 0;
}

int parse_spec(const char* spec) {
  Device d;
  std::string s(spec);
  size_t pos = 0;
  while (pos <= s.size()) {
    size_t end = s.find(';', pos);
    if (end == std::string::npos) end = s.size();
    const std::string item = s.substr(pos, end - pos);
    pos = end + 1;
    if (item.empty()) continue;
    const size_t eq = item.find('=');
    if (eq == std::string::npos) return -1;
    const std::string k = item.substr(0, eq), v = item.substr(eq + 1);
    if (k == "path") std::snprintf(d.path, sizeof d.path, "%s", v.c_str());
    else if (k == "card") std::snprintf(d.card, sizeof d.card, "%s", v.c_str());
    else if (k == "minor") d.minor = std::atoi(v.c_str());
    else if (k == "fps") d.fps = uint32_t(std::atoi(v.c_str()));
    else if (k == "buffers_max") d.buffers_max = uint32_t(std::atoi(v.c_str()));
    else if (k == "refuse") d.refuse = fourcc_of(v);
    else if (k == "size") {
      if (std::sscanf(v.c_str(), "%ux%u", &d.width, &d.height) != 2) return -1;
    } else if (k == "formats") {
      size_t p = 0;
      while (p <= v.size() && d.n_formats < kMaxFormats) {
        size_t e = v.find(',', p);
        if (e == std::string::npos) e = v.size();
        const uint32_t f = fourcc_of(v.substr(p, e - p));
        if (!f) return -1;
        d.formats[d.n_formats++] = f;
        p = e + 1;
      }
    } else if (k == "jpeg") {
      REAL(fopen, FILE* (*)(const char*, const char*));
      FILE* f = real_fopen(v.c_str(), "rb");
      if (!f) return -1;
      std::fseek(f, 0, SEEK_END);
      const long n = std::ftell(f);
      std::fseek(f, 0, SEEK_SET);
      std::free(d.jpeg);
      d.jpeg = static_cast<uint8_t*>(std::malloc(n > 0 ? size_t(n) : 1));
      d.jpeg_size = n > 0 ? std::fread(d.jpeg, 1, size_t(n), f) : 0;
      std::fclose(f);
    } else {
      return -1;
    }
  }
  if (!d.card[0]) std::snprintf(d.card, sizeof d.card, "Emulated camera");
  if (!d.path[0] || d.n_formats == 0 || d.width == 0 || d.height == 0 || d.fps == 0) return -1;
  if (d.buffers_max < 2 || d.buffers_max > kMaxBuffers) d.buffers_max = kMaxBuffers;
  set_format(d, d.formats[0]);
  d.used = true;
  Lock lock;
  Device* slot = find_path(d.path);
  if (slot) {
    forget_files(*slot);
    std::free(slot->jpeg);
  }
  if (!slot)
    for (Device& x : g_devices)
      if (!x.used) {
        slot = &x;
        break;
      }
  if (!slot) return -1;
  *slot = d;
  return 0;
}

void configure_from_env() {
  const char* env = std::getenv("EP_V4L2_EMU");
  if (!env) return;
  std::string all(env);
  size_t pos = 0;
  while (pos <= all.size()) {
    size_t end = all.find('|', pos);
    if (end == std::string::npos) end = all.size();
    if (end > pos && parse_spec(all.substr(pos, end - pos).c_str()) != 0)
      std::fprintf(stderr, "v4l2 emulator: bad device spec '%s'\n", all.substr(pos, end - pos).c_str());
    pos = end + 1;
  }
}
void ensure_env() { pthread_once(&g_env_once, configure_from_env); }

// ---------------------------------------------------------------- frame production
void fill(Device& d, uint32_t index, uint8_t* p) {
  const uint32_t w = d.width, h = d.height;
  Buffer& b = d.bufs[index];
  switch (d.fourcc) {
    case V4L2_PIX_FMT_YUYV:
    case V4L2_PIX_FMT_UYVY:
      for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; x += 2) {
          uint8_t* q = p + size_t(y) * d.bpl + x * 2;
          const uint8_t luma = x < w / 2 ? 200 : 50;
          if (d.fourcc == V4L2_PIX_FMT_YUYV) { q[0] = luma; q[1] = 128; q[2] = luma; q[3] = 128; }
          else { q[0] = 128; q[1] = luma; q[2] = 128; q[3] = luma; }
        }
      b.bytesused = d.sizeimage;
      break;
    case V4L2_PIX_FMT_RGB24:
    case V4L2_PIX_FMT_BGR24:
      for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x) {
          uint8_t* q = p + size_t(y) * d.bpl + x * 3;
          const bool red = x < w / 2;  // left half red, right half blue, in either byte order
          const uint8_t r = red ? 255 : 0, bl = red ? 0 : 255;
          if (d.fourcc == V4L2_PIX_FMT_RGB24) { q[0] = r; q[1] = 0; q[2] = bl; }
          else { q[0] = bl; q[1] = 0; q[2] = r; }
        }
      b.bytesused = d.sizeimage;
      break;
    case V4L2_PIX_FMT_Z16:
    case V4L2_PIX_FMT_Y16:
      for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x) {
          const uint16_t v = uint16_t(1000 + y);
          std::memcpy(p + size_t(y) * d.bpl + x * 2, &v, 2);
        }
      b.bytesused = d.sizeimage;
      break;
    default: {  // MJPEG / JPEG
      const size_t n = d.jpeg_size < d.sizeimage ? d.jpeg_size : d.sizeimage;
      if (n) std::memcpy(p, d.jpeg, n);
      b.bytesused = uint32_t(n);
    }
  }
}

bool due(const timespec& now, const timespec& t) {
  return now.tv_sec > t.tv_sec || (now.tv_sec == t.tv_sec && now.tv_nsec >= t.tv_nsec);
}
void add_ms(timespec* t, long ms) {
  t->tv_nsec += (ms % 1000) * 1000000L;
  t->tv_sec += ms / 1000 + t->tv_nsec / 1000000000L;
  t->tv_nsec %= 1000000000L;
}

void produce(Device& d, const timespec& now) {
  if (!d.streaming || d.unplugged || d.paused || d.q_count == 0 || !due(now, d.next_due)) return;
  const uint32_t index = d.queue[d.q_head];
  d.q_head = (d.q_head + 1) % kMaxBuffers;
  --d.q_count;
  REAL(mmap, void* (*)(void*, size_t, int, int, int, off_t));
  Buffer& b = d.bufs[index];
  void* p = real_mmap(nullptr, b.span, PROT_READ | PROT_WRITE, MAP_SHARED, d.memfd, off_t(b.offset));
  if (p != MAP_FAILED) {
    fill(d, index, static_cast<uint8_t*>(p));
    REAL(munmap, int (*)(void*, size_t));
    real_munmap(p, b.span);
  }
  b.flags = 0;
  if (d.corrupt_next > 0) {
    --d.corrupt_next;
    b.flags |= V4L2_BUF_FLAG_ERROR;
  }
  if (d.short_next > 0) {
    --d.short_next;
    b.bytesused /= 2;
  }
  b.sequence = d.sequence++;
  timespec mono;
  clock_gettime(CLOCK_MONOTONIC, &mono);
  long long us = (long long)mono.tv_sec * 1000000 + mono.tv_nsec / 1000 + d.ts_offset_us;
  b.timestamp.tv_sec = us / 1000000;
  b.timestamp.tv_usec = us % 1000000;
  b.queued = false;
  b.done = true;
  d.done[(d.d_head + d.d_count) % kMaxBuffers] = index;
  ++d.d_count;
  ++d.frames;
  notify_files(d);
  d.next_due = now;
  add_ms(&d.next_due, 1000 / long(d.fps) + d.delay_ms);
}

void* producer_thread(void*) {
  for (;;) {
    timespec now;
    {
      Lock lock;
      clock_gettime(CLOCK_MONOTONIC, &now);
      for (Device& d : g_devices)
        if (d.used) produce(d, now);
    }
    const timespec tick{0, 1000000};
    nanosleep(&tick, nullptr);
  }
  return nullptr;
}

void start_producer() {
  if (g_thread_started) return;
  g_thread_started = true;
  pthread_t t;
  pthread_create(&t, nullptr, producer_thread, nullptr);
  pthread_detach(t);
}

// ---------------------------------------------------------------- ioctls
void copy_str(uint8_t* dst, size_t cap, const std::string& s) {
  std::memset(dst, 0, cap);
  std::memcpy(dst, s.data(), s.size() < cap - 1 ? s.size() : cap - 1);
}

bool listed(const Device& d, uint32_t f) {
  for (int i = 0; i < d.n_formats; ++i)
    if (d.formats[i] == f) return true;
  return false;
}

void describe_format(const Device& d, v4l2_pix_format* p, uint32_t fourcc) {
  std::memset(p, 0, sizeof *p);
  p->width = d.width;
  p->height = d.height;
  p->pixelformat = fourcc;
  p->field = V4L2_FIELD_NONE;
  p->bytesperline = compressed(fourcc) ? 0 : d.width * bytes_per_pixel(fourcc);
  p->sizeimage = compressed(fourcc) ? d.width * d.height * 2 : p->bytesperline * d.height;
  const bool depth = fourcc == V4L2_PIX_FMT_Z16 || fourcc == V4L2_PIX_FMT_Y16;
  p->colorspace = depth ? V4L2_COLORSPACE_RAW : V4L2_COLORSPACE_SRGB;
  p->xfer_func = depth ? V4L2_XFER_FUNC_NONE : V4L2_XFER_FUNC_SRGB;
  p->ycbcr_enc = (fourcc == V4L2_PIX_FMT_YUYV || fourcc == V4L2_PIX_FMT_UYVY || compressed(fourcc)) ? V4L2_YCBCR_ENC_601
                                                                                                   : V4L2_YCBCR_ENC_DEFAULT;
  p->quantization = depth ? V4L2_QUANTIZATION_FULL_RANGE
                    : (fourcc == V4L2_PIX_FMT_RGB24 || fourcc == V4L2_PIX_FMT_BGR24 || compressed(fourcc))
                        ? V4L2_QUANTIZATION_FULL_RANGE
                        : V4L2_QUANTIZATION_LIM_RANGE;
  if (p->ycbcr_enc == V4L2_YCBCR_ENC_DEFAULT) p->ycbcr_enc = V4L2_YCBCR_ENC_601;
  if (depth || fourcc == V4L2_PIX_FMT_RGB24 || fourcc == V4L2_PIX_FMT_BGR24) p->ycbcr_enc = V4L2_YCBCR_ENC_DEFAULT;
}

// The format the device settles on for a request: listed and not refused, else the first one.
uint32_t settle(const Device& d, uint32_t want) {
  if (listed(d, want) && want != d.refuse) return want;
  for (int i = 0; i < d.n_formats; ++i)
    if (d.formats[i] != d.refuse) return d.formats[i];
  return d.formats[0];
}

void fill_buffer(const Device& d, uint32_t i, v4l2_buffer* b) {
  const uint32_t type = b->type;
  std::memset(b, 0, sizeof *b);
  b->type = type;
  b->memory = V4L2_MEMORY_MMAP;
  b->index = i;
  const Buffer& x = d.bufs[i];
  b->length = x.length;
  b->m.offset = uint32_t(x.offset);
  b->field = V4L2_FIELD_NONE;
  b->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_EOF | x.flags;
  if (x.queued) b->flags |= V4L2_BUF_FLAG_QUEUED;
  if (x.done) b->flags |= V4L2_BUF_FLAG_DONE;
  b->bytesused = x.bytesused;
  b->sequence = x.sequence;
  b->timestamp = x.timestamp;
}

int fail(int e) {
  errno = e;
  return -1;
}

int max_priority(const Device& d) {
  int p = V4L2_PRIORITY_UNSET;
  for (int i = 0; i < d.files_end; ++i)
    if (live(d.files[i]) && d.files[i].priority > p) p = d.files[i].priority;
  return p;
}

// Another file holds the queue's buffers: its queue ioctls are not this file's to make.
bool busy(const Device& d, const File& f) { return d.owner != kNoOwner && d.owner != slot_of(d, f); }

// The ioctls the V4L2 core refuses (EBUSY) to a file whose priority another file outranks.
bool priority_checked(unsigned long request) {
  switch (request) {
    case VIDIOC_S_FMT:
    case VIDIOC_S_PARM:
    case VIDIOC_S_INPUT:
    case VIDIOC_S_PRIORITY:
    case VIDIOC_REQBUFS:
    case VIDIOC_CREATE_BUFS:
    case VIDIOC_STREAMON:
    case VIDIOC_STREAMOFF:
      return true;
    default:
      return false;
  }
}

// Appends n buffers of `length` bytes to the memfd; false (nothing added) when out of memory.
bool add_buffers(Device& d, uint32_t n, uint32_t length) {
  const size_t page = size_t(sysconf(_SC_PAGESIZE));
  const size_t span = (size_t(length) + page - 1) / page * page;
  if (d.memfd < 0) d.memfd = memfd_create("ep_v4l2_emu", MFD_CLOEXEC);
  if (d.memfd < 0 || ftruncate(d.memfd, off_t(d.mem_size + span * n)) != 0) return false;
  for (uint32_t k = 0; k < n; ++k) {
    Buffer& b = d.bufs[d.n_buffers + k];
    b = Buffer{};
    b.offset = d.mem_size + span * k;
    b.span = span;
    b.length = length;
  }
  d.mem_size += span * n;
  d.n_buffers += n;
  return true;
}

int device_ioctl(Device& d, File& f, unsigned long request, void* arg) {
  if (d.unplugged || f.dead) return fail(ENODEV);
  if (!arg) return fail(_IOC_DIR(request) == _IOC_NONE ? ENOTTY : EFAULT);
  if (priority_checked(request) && f.priority < max_priority(d)) return fail(EBUSY);
  switch (request) {
    case VIDIOC_QUERYCAP: {
      auto* c = static_cast<v4l2_capability*>(arg);
      std::memset(c, 0, sizeof *c);
      copy_str(c->driver, sizeof c->driver, "ep_v4l2_emu");
      copy_str(c->card, sizeof c->card, d.card);
      char bus[32];
      std::snprintf(bus, sizeof bus, "platform:ep-emu-%d", d.minor);
      copy_str(c->bus_info, sizeof c->bus_info, bus);
      c->version = (6u << 16) | (1u << 8);
      c->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
      c->capabilities = c->device_caps | V4L2_CAP_DEVICE_CAPS;
      c->device_caps |= V4L2_CAP_EXT_PIX_FORMAT;
      c->capabilities |= V4L2_CAP_EXT_PIX_FORMAT;
      return 0;
    }
    case VIDIOC_ENUM_FMT: {
      auto* f = static_cast<v4l2_fmtdesc*>(arg);
      if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || f->index >= uint32_t(d.n_formats)) return fail(EINVAL);
      const uint32_t index = f->index, type = f->type;
      std::memset(f, 0, sizeof *f);
      f->index = index;
      f->type = type;
      f->pixelformat = d.formats[index];
      f->flags = compressed(f->pixelformat) ? V4L2_FMT_FLAG_COMPRESSED : 0;
      const char* names[] = {"YUYV 4:2:2", "UYVY 4:2:2", "24-bit RGB 8-8-8", "24-bit BGR 8-8-8", "Motion-JPEG",
                             "JFIF JPEG", "16-bit Depth", "16-bit Greyscale"};
      const uint32_t order[] = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_UYVY, V4L2_PIX_FMT_RGB24, V4L2_PIX_FMT_BGR24,
                                V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_JPEG, V4L2_PIX_FMT_Z16, V4L2_PIX_FMT_Y16};
      for (int i = 0; i < 8; ++i)
        if (order[i] == f->pixelformat) copy_str(f->description, sizeof f->description, names[i]);
      return 0;
    }
    case VIDIOC_G_FMT:
    case VIDIOC_S_FMT:
    case VIDIOC_TRY_FMT: {
      auto* f = static_cast<v4l2_format*>(arg);
      if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
      if (request == VIDIOC_G_FMT) {
        describe_format(d, &f->fmt.pix, d.fourcc);
        return 0;
      }
      const uint32_t chosen = settle(d, f->fmt.pix.pixelformat);
      if (request == VIDIOC_S_FMT) {
        if (d.n_buffers) return fail(EBUSY);
        set_format(d, chosen);
      }
      describe_format(d, &f->fmt.pix, chosen);
      return 0;
    }
    case VIDIOC_ENUM_FRAMESIZES: {
      auto* s = static_cast<v4l2_frmsizeenum*>(arg);
      if (s->index != 0 || !listed(d, s->pixel_format)) return fail(EINVAL);
      const uint32_t pf = s->pixel_format;
      std::memset(s, 0, sizeof *s);
      s->pixel_format = pf;
      s->type = V4L2_FRMSIZE_TYPE_DISCRETE;
      s->discrete.width = d.width;
      s->discrete.height = d.height;
      return 0;
    }
    case VIDIOC_ENUM_FRAMEINTERVALS: {
      auto* i = static_cast<v4l2_frmivalenum*>(arg);
      if (i->index != 0 || !listed(d, i->pixel_format) || i->width != d.width || i->height != d.height)
        return fail(EINVAL);
      const uint32_t pf = i->pixel_format, w = i->width, h = i->height;
      std::memset(i, 0, sizeof *i);
      i->pixel_format = pf;
      i->width = w;
      i->height = h;
      i->type = V4L2_FRMIVAL_TYPE_DISCRETE;
      i->discrete.numerator = 1;
      i->discrete.denominator = d.fps;
      return 0;
    }
    case VIDIOC_G_PARM:
    case VIDIOC_S_PARM: {
      auto* p = static_cast<v4l2_streamparm*>(arg);
      if (p->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
      std::memset(&p->parm, 0, sizeof p->parm);
      p->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
      p->parm.capture.timeperframe.numerator = 1;
      p->parm.capture.timeperframe.denominator = d.fps;  // one fixed rate
      return 0;
    }
    case VIDIOC_ENUMINPUT: {
      auto* in = static_cast<v4l2_input*>(arg);
      if (in->index != 0) return fail(EINVAL);
      std::memset(in, 0, sizeof *in);
      copy_str(in->name, sizeof in->name, "Camera");
      in->type = V4L2_INPUT_TYPE_CAMERA;
      return 0;
    }
    case VIDIOC_G_INPUT:
      *static_cast<int*>(arg) = 0;
      return 0;
    case VIDIOC_S_INPUT:
      return *static_cast<int*>(arg) == 0 ? 0 : fail(EINVAL);
    case VIDIOC_G_PRIORITY:  // the device's: the highest of its files'
      *static_cast<uint32_t*>(arg) = uint32_t(max_priority(d));
      return 0;
    case VIDIOC_S_PRIORITY: {
      const uint32_t p = *static_cast<uint32_t*>(arg);
      if (p != V4L2_PRIORITY_BACKGROUND && p != V4L2_PRIORITY_INTERACTIVE && p != V4L2_PRIORITY_RECORD)
        return fail(EINVAL);
      f.priority = int(p);
      return 0;
    }
    case VIDIOC_REQBUFS: {
      auto* r = static_cast<v4l2_requestbuffers*>(arg);
      std::memset(r->reserved, 0, sizeof r->reserved);
      r->capabilities = V4L2_BUF_CAP_SUPPORTS_MMAP;
      r->flags = 0;
      if (r->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || r->memory != V4L2_MEMORY_MMAP) return fail(EINVAL);
      if (busy(d, f) || d.streaming) return fail(EBUSY);  // count 0 included, as vb2 answers
      for (void* m : d.mapped)
        if (m) return fail(EBUSY);  // buffers still mapped cannot be freed
      release_buffers(d);
      if (r->count == 0) return 0;  // and the queue has no owner any more
      const uint32_t n = r->count > d.buffers_max ? d.buffers_max : (r->count < 2 ? 2 : r->count);
      if (!add_buffers(d, n, d.sizeimage)) {
        release_buffers(d);
        return fail(ENOMEM);
      }
      d.owner = slot_of(d, f);
      r->count = n;
      return 0;
    }
    case VIDIOC_CREATE_BUFS: {
      auto* c = static_cast<v4l2_create_buffers*>(arg);
      std::memset(c->reserved, 0, sizeof c->reserved);
      c->capabilities = V4L2_BUF_CAP_SUPPORTS_MMAP;
      c->flags = 0;
      c->index = d.n_buffers;
      if (c->memory != V4L2_MEMORY_MMAP || c->format.type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
      if (c->count == 0) return 0;  // only checks the memory and type
      if (busy(d, f)) return fail(EBUSY);
      if (c->format.fmt.pix.sizeimage < d.sizeimage) return fail(EINVAL);  // too small for the format
      if (d.n_buffers >= d.buffers_max) return fail(ENOBUFS);
      const uint32_t room = d.buffers_max - d.n_buffers, n = c->count < room ? c->count : room;
      if (!add_buffers(d, n, c->format.fmt.pix.sizeimage)) return fail(ENOMEM);
      d.owner = slot_of(d, f);
      c->count = n;
      return 0;
    }
    case VIDIOC_QUERYBUF: {  // any file may look at (and map) the buffers
      auto* b = static_cast<v4l2_buffer*>(arg);
      if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->index >= d.n_buffers) return fail(EINVAL);
      fill_buffer(d, b->index, b);
      return 0;
    }
    case VIDIOC_QBUF: {
      auto* b = static_cast<v4l2_buffer*>(arg);
      if (busy(d, f)) return fail(EBUSY);
      if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP || b->index >= d.n_buffers)
        return fail(EINVAL);
      Buffer& x = d.bufs[b->index];
      if (x.queued || x.done) return fail(EINVAL);
      x.queued = true;
      x.flags = 0;
      d.queue[(d.q_head + d.q_count) % kMaxBuffers] = b->index;
      ++d.q_count;
      fill_buffer(d, b->index, b);
      return 0;
    }
    case VIDIOC_DQBUF: {
      auto* b = static_cast<v4l2_buffer*>(arg);
      if (busy(d, f)) return fail(EBUSY);
      if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP) return fail(EINVAL);
      if (!d.streaming) return fail(EINVAL);
      if (d.d_count == 0) {
        const int fd = f.app_fd;
        const bool nonblocking = fcntl(fd, F_GETFL) & O_NONBLOCK;
        if (nonblocking) return fail(EAGAIN);
        // Blocking: wait for a readiness byte without holding the device lock.
        pthread_mutex_unlock(&g_mutex);
        pollfd p{fd, POLLIN, 0};
        poll(&p, 1, 5000);
        pthread_mutex_lock(&g_mutex);
        if (f.app_fd != fd) return fail(EBADF);  // closed meanwhile
        if (d.unplugged || f.dead) return fail(ENODEV);
        if (busy(d, f)) return fail(EBUSY);
        if (!d.streaming || d.d_count == 0) return fail(EAGAIN);
      }
      consume_files(d);
      const uint32_t i = d.done[d.d_head];
      d.d_head = (d.d_head + 1) % kMaxBuffers;
      --d.d_count;
      d.bufs[i].done = false;
      fill_buffer(d, i, b);
      return 0;
    }
    case VIDIOC_STREAMON:
    case VIDIOC_STREAMOFF: {
      const int type = *static_cast<int*>(arg);
      if (busy(d, f)) return fail(EBUSY);
      if (type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
      if (request == VIDIOC_STREAMON) {
        if (!d.n_buffers) return fail(EINVAL);
        if (!d.streaming) {
          d.streaming = true;
          d.sequence = 0;
          clock_gettime(CLOCK_MONOTONIC, &d.next_due);
          start_producer();
        }
        return 0;
      }
      stop_streaming(d);
      return 0;
    }
    default:
      return fail(ENOTTY);
  }
}

// ---------------------------------------------------------------- file operations
int open_device(Device& d, int flags) {
  if (d.unplugged) return fail(ENOENT);
  File* f = nullptr;
  for (File& x : d.files)
    if (x.app_fd < 0) {
      f = &x;
      break;
    }
  if (!f) return fail(EMFILE);  // the fixed file table is full
  int sv[2];
  if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) return -1;
  if (flags & O_NONBLOCK) fcntl(sv[0], F_SETFL, O_NONBLOCK);
  *f = File{};
  f->app_fd = sv[0];
  f->peer_fd = sv[1];
  if (slot_of(d, *f) >= d.files_end) d.files_end = slot_of(d, *f) + 1;
  write_ready(f->peer_fd, d.d_count);  // a file opened mid-stream sees the buffers already waiting
  ++d.opens;
  return sv[0];
}

// /sys/dev/char/81:N/uevent, which v4l-utils reads to name the node.
int open_uevent(const char* path) {
  unsigned minor = 0;
  if (std::sscanf(path, "/sys/dev/char/81:%u/uevent", &minor) != 1) return -2;
  for (Device& d : g_devices) {
    if (!d.used || d.minor != int(minor)) continue;
    const char* name = std::strncmp(d.path, "/dev/", 5) == 0 ? d.path + 5 : d.path;
    char text[256];
    const int len = std::snprintf(text, sizeof text, "MAJOR=81\nMINOR=%u\nDEVNAME=%s\n", minor, name);
    const int fd = memfd_create("uevent", MFD_CLOEXEC);
    REAL(write, ssize_t (*)(int, const void*, size_t));
    (void)real_write(fd, text, size_t(len));
    lseek(fd, 0, SEEK_SET);
    return fd;
  }
  return -2;
}

int maybe_open(const char* path, int flags, bool* handled) {
  ensure_env();
  Lock lock;
  *handled = true;
  if (Device* d = find_path(path)) return open_device(*d, flags);
  if (path && std::strncmp(path, "/sys/dev/char/81:", 17) == 0) {
    const int fd = open_uevent(path);
    if (fd != -2) return fd;
  }
  *handled = false;
  return -1;
}

void fake_stat(const Device& d, struct stat* st) {
  std::memset(st, 0, sizeof *st);
  st->st_mode = S_IFCHR | 0660;
  st->st_rdev = makedev(81, unsigned(d.minor));
  st->st_nlink = 1;
  st->st_blksize = 4096;
}

int stat_path(const char* path, struct stat* st, bool* handled) {
  ensure_env();
  Lock lock;
  Device* d = find_path(path);
  *handled = d != nullptr;
  if (!d) return 0;
  if (d->unplugged) return fail(ENOENT);
  fake_stat(*d, st);
  return 0;
}

int stat_fd(int fd, struct stat* st, bool* handled) {
  Lock lock;
  Device* d = find_fd(fd);
  *handled = d != nullptr;
  if (d) fake_stat(*d, st);
  return 0;
}

}  // namespace

// ---------------------------------------------------------------- control API
extern "C" int ep_v4l2_emu_configure(const char* spec) {
  ensure_env();
  return spec ? parse_spec(spec) : -1;
}

extern "C" void ep_v4l2_emu_reset(void) {
  Lock lock;
  for (Device& d : g_devices) {
    if (d.used) forget_files(d);
    std::free(d.jpeg);
    d = Device{};
  }
}

extern "C" int ep_v4l2_emu_set(const char* path, const char* key, long value) {
  ensure_env();
  Lock lock;
  Device* d = find_path(path);
  if (!d) return -1;
  const std::string k(key);
  if (k == "unplug") {
    const bool was = d->unplugged;
    d->unplugged = value != 0;
    if (d->unplugged && !was) {
      for (int i = 0; i < d->files_end; ++i) {
        close_real(d->files[i].peer_fd);  // every open file now reports POLLHUP
        d->files[i].peer_fd = -1;
      }
      d->streaming = false;
    }
    if (!d->unplugged && was) {
      release_queue(*d);
      for (int i = 0; i < d->files_end; ++i) d->files[i].dead = true;  // old fds stay dead; new opens work
    }
  } else if (k == "pause") d->paused = value != 0;
  else if (k == "delay_ms") d->delay_ms = value;
  else if (k == "corrupt_next") d->corrupt_next = value;
  else if (k == "short_next") d->short_next = value;
  else if (k == "timestamp_offset_us") d->ts_offset_us = value;
  else return -1;
  return 0;
}

extern "C" long ep_v4l2_emu_get(const char* path, const char* key) {
  ensure_env();
  Lock lock;
  Device* d = find_path(path);
  if (!d) return -1;
  const std::string k(key);
  if (k == "frames") return d->frames;
  if (k == "opens") return d->opens;
  if (k == "streaming") return d->streaming;
  if (k == "files") {
    long n = 0;
    for (int i = 0; i < d->files_end; ++i) n += live(d->files[i]);
    return n;
  }
  return -1;
}

// ---------------------------------------------------------------- interposed libc entry points
extern "C" {

int open(const char* path, int flags, ...) {
  mode_t mode = 0;
  if (flags & (O_CREAT | O_TMPFILE)) {
    va_list ap;
    va_start(ap, flags);
    mode = mode_t(va_arg(ap, int));
    va_end(ap);
  }
  bool handled;
  const int r = maybe_open(path, flags, &handled);
  if (handled) return r;
  REAL(open, int (*)(const char*, int, ...));
  return real_open(path, flags, mode);
}
int open64(const char* path, int flags, ...) {
  mode_t mode = 0;
  if (flags & (O_CREAT | O_TMPFILE)) {
    va_list ap;
    va_start(ap, flags);
    mode = mode_t(va_arg(ap, int));
    va_end(ap);
  }
  bool handled;
  const int r = maybe_open(path, flags, &handled);
  if (handled) return r;
  REAL(open64, int (*)(const char*, int, ...));
  return real_open64(path, flags, mode);
}
int __open_2(const char* path, int flags) {
  bool handled;
  const int r = maybe_open(path, flags, &handled);
  if (handled) return r;
  REAL(__open_2, int (*)(const char*, int));
  return real___open_2(path, flags);
}
int __open64_2(const char* path, int flags) {
  bool handled;
  const int r = maybe_open(path, flags, &handled);
  if (handled) return r;
  REAL(__open64_2, int (*)(const char*, int));
  return real___open64_2(path, flags);
}
int openat(int dirfd, const char* path, int flags, ...) {
  mode_t mode = 0;
  if (flags & (O_CREAT | O_TMPFILE)) {
    va_list ap;
    va_start(ap, flags);
    mode = mode_t(va_arg(ap, int));
    va_end(ap);
  }
  if (path[0] == '/') {
    bool handled;
    const int r = maybe_open(path, flags, &handled);
    if (handled) return r;
  }
  REAL(openat, int (*)(int, const char*, int, ...));
  return real_openat(dirfd, path, flags, mode);
}
int openat64(int dirfd, const char* path, int flags, ...) {
  mode_t mode = 0;
  if (flags & (O_CREAT | O_TMPFILE)) {
    va_list ap;
    va_start(ap, flags);
    mode = mode_t(va_arg(ap, int));
    va_end(ap);
  }
  if (path[0] == '/') {
    bool handled;
    const int r = maybe_open(path, flags, &handled);
    if (handled) return r;
  }
  REAL(openat64, int (*)(int, const char*, int, ...));
  return real_openat64(dirfd, path, flags, mode);
}

FILE* fopen(const char* path, const char* mode) {
  if (path && std::strncmp(path, "/sys/dev/char/81:", 17) == 0) {
    bool handled;
    const int fd = maybe_open(path, O_RDONLY, &handled);
    if (handled && fd >= 0) return fdopen(fd, "r");
  }
  REAL(fopen, FILE* (*)(const char*, const char*));
  return real_fopen(path, mode);
}
FILE* fopen64(const char* path, const char* mode) {
  if (path && std::strncmp(path, "/sys/dev/char/81:", 17) == 0) {
    bool handled;
    const int fd = maybe_open(path, O_RDONLY, &handled);
    if (handled && fd >= 0) return fdopen(fd, "r");
  }
  REAL(fopen64, FILE* (*)(const char*, const char*));
  return real_fopen64(path, mode);
}

int close(int fd) {
  {
    Lock lock;
    File* f = nullptr;
    if (Device* d = find_fd(fd, &f)) close_file(*d, *f);
  }
  REAL(close, int (*)(int));
  return real_close(fd);
}

int ioctl(int fd, unsigned long request, ...) {
  va_list ap;
  va_start(ap, request);
  void* arg = va_arg(ap, void*);
  va_end(ap);
  {
    Lock lock;
    File* f = nullptr;
    if (Device* d = find_fd(fd, &f)) return device_ioctl(*d, *f, request, arg);
  }
  REAL(ioctl, int (*)(int, unsigned long, ...));
  return real_ioctl(fd, request, arg);
}

void* mmap(void* addr, size_t length, int prot, int flags, int fd, off_t offset) {
  REAL(mmap, void* (*)(void*, size_t, int, int, int, off_t));
  int memfd = -1;
  {
    Lock lock;
    File* f = nullptr;
    if (Device* d = find_fd(fd, &f)) {
      if (d->unplugged || f->dead) {
        errno = ENODEV;
        return MAP_FAILED;
      }
      // Any file of the device may map a buffer, by the offset QUERYBUF gives.
      const Buffer* b = nullptr;
      for (uint32_t i = 0; i < d->n_buffers; ++i)
        if (offset >= 0 && d->bufs[i].offset == size_t(offset)) b = &d->bufs[i];
      if (!(flags & MAP_SHARED) || !b || length == 0 || length > b->span) {
        errno = EINVAL;
        return MAP_FAILED;
      }
      memfd = d->memfd;
    }
  }
  void* p = real_mmap(addr, length, prot, flags, memfd >= 0 ? memfd : fd, offset);
  if (memfd >= 0 && p != MAP_FAILED) {
    Lock lock;
    if (Device* d = find_fd(fd))
      for (void*& m : d->mapped)
        if (!m) {
          m = p;
          break;
        }
  }
  return p;
}

int munmap(void* addr, size_t length) {
  {
    Lock lock;
    for (Device& d : g_devices)
      for (void*& m : d.mapped)
        if (m == addr) m = nullptr;
  }
  REAL(munmap, int (*)(void*, size_t));
  return real_munmap(addr, length);
}

// No read()/write() I/O on a streaming-only device: EINVAL, as V4L2 drivers without
// V4L2_CAP_READWRITE answer.
ssize_t read(int fd, void* buf, size_t n) {
  {
    Lock lock;
    File* f = nullptr;
    if (Device* d = find_fd(fd, &f)) {
      errno = d->unplugged || f->dead ? ENODEV : EINVAL;
      return -1;
    }
  }
  REAL(read, ssize_t (*)(int, void*, size_t));
  return real_read(fd, buf, n);
}
ssize_t write(int fd, const void* buf, size_t n) {
  {
    Lock lock;
    File* f = nullptr;
    if (Device* d = find_fd(fd, &f)) {
      errno = d->unplugged || f->dead ? ENODEV : EINVAL;
      return -1;
    }
  }
  REAL(write, ssize_t (*)(int, const void*, size_t));
  return real_write(fd, buf, n);
}
void* mmap64(void* addr, size_t length, int prot, int flags, int fd, off_t offset) {
  return mmap(addr, length, prot, flags, fd, offset);
}

int stat(const char* path, struct stat* st) {
  bool handled;
  const int r = stat_path(path, st, &handled);
  if (handled) return r;
  REAL(stat, int (*)(const char*, struct stat*));
  return real_stat(path, st);
}
int stat64(const char* path, struct stat64* st) {
  bool handled;
  const int r = stat_path(path, reinterpret_cast<struct stat*>(st), &handled);
  if (handled) return r;
  REAL(stat64, int (*)(const char*, struct stat64*));
  return real_stat64(path, st);
}
int lstat(const char* path, struct stat* st) {
  bool handled;
  const int r = stat_path(path, st, &handled);
  if (handled) return r;
  REAL(lstat, int (*)(const char*, struct stat*));
  return real_lstat(path, st);
}
int lstat64(const char* path, struct stat64* st) {
  bool handled;
  const int r = stat_path(path, reinterpret_cast<struct stat*>(st), &handled);
  if (handled) return r;
  REAL(lstat64, int (*)(const char*, struct stat64*));
  return real_lstat64(path, st);
}
int fstat(int fd, struct stat* st) {
  bool handled;
  const int r = stat_fd(fd, st, &handled);
  if (handled) return r;
  REAL(fstat, int (*)(int, struct stat*));
  return real_fstat(fd, st);
}
int fstat64(int fd, struct stat64* st) {
  bool handled;
  const int r = stat_fd(fd, reinterpret_cast<struct stat*>(st), &handled);
  if (handled) return r;
  REAL(fstat64, int (*)(int, struct stat64*));
  return real_fstat64(fd, st);
}
int fstatat(int dirfd, const char* path, struct stat* st, int flags) {
  bool handled = false;
  int r = 0;
  if (path[0] == '/') r = stat_path(path, st, &handled);
  else if (!path[0] && (flags & AT_EMPTY_PATH)) r = stat_fd(dirfd, st, &handled);
  if (handled) return r;
  REAL(fstatat, int (*)(int, const char*, struct stat*, int));
  return real_fstatat(dirfd, path, st, flags);
}
int fstatat64(int dirfd, const char* path, struct stat64* st, int flags) {
  return fstatat(dirfd, path, reinterpret_cast<struct stat*>(st), flags);
}

}  // extern "C"
