// Host memory of this process as the kernel reports it (/proc/self/status), read without any
// heap allocation so that it can be sampled inside the frame loop.
#pragma once

#include <cstdint>

#include "embodied/core/status.h"

namespace ep {

struct ProcessMemory {
  uint64_t rss_bytes = 0;       // VmRSS: resident now
  uint64_t peak_rss_bytes = 0;  // VmHWM: the high-water mark of the resident set
};

// Reads VmRSS and VmHWM (kIoError when /proc is unavailable, kCorruptData when unparsable).
Expected<ProcessMemory> read_process_memory();

// Bytes of a file (e.g. the running binary, /proc/self/exe); kIoError when it cannot be read.
Expected<uint64_t> file_bytes(const char* path);

}  // namespace ep
