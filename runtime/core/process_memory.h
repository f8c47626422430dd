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

// Returns the heap memory freed by the start-up (packed weights, parsing, pipeline creation) to
// the system, so that it leaves the resident set (glibc keeps freed memory otherwise). Call once,
// after start-up; it may take milliseconds.
void release_freed_heap();

// Drops this process's resident pages of the shader compiler's code (libLLVM, which a Mesa
// driver such as lavapipe loads to compile pipelines: 45 MiB once touched), where its mappings
// are clean (read-only, no private copies): the pages stay in the page cache and are mapped
// again if the driver compiles later. Call after the first frame, when every pipeline is
// compiled. Allocates nothing; the number of bytes released (0 without such a library).
uint64_t release_compiler_code();

// Bytes of a file (e.g. the running binary, /proc/self/exe); kIoError when it cannot be read.
Expected<uint64_t> file_bytes(const char* path);

}  // namespace ep
