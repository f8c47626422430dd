// A user-space V4L2 capture device for tests: a shared library that answers open/ioctl/mmap/
// close/stat (and fopen of the node's sysfs uevent) for configured device paths, so the V4L2
// driver and v4l2-compliance run against it unchanged. Loaded with LD_PRELOAD (configured by
// EP_V4L2_EMU) or linked into a test binary (configured by the functions below).
//
// A device spec: "path=/dev/video0;formats=YUYV,MJPG;size=640x480;fps=30;buffers_max=8;
//                 refuse=MJPG;jpeg=/path/frame.jpg;card=Emulated camera;minor=0"
// Several specs in EP_V4L2_EMU are separated by '|'.
//
// A node may be open many times (up to 128 files; then EMFILE), as a kernel node can: formats,
// parameters and priorities follow the V4L2 core's rules across files, and the file that
// allocates buffers (REQBUFS, CREATE_BUFS) owns the queue: the others' REQBUFS/CREATE_BUFS/
// QBUF/DQBUF/STREAMON/STREAMOFF fail with EBUSY until the owner frees them (REQBUFS 0) or
// closes (which stops the stream and frees the buffers; existing mappings stay valid).
//
// Readiness goes through a real socketpair per file, so poll/select/epoll work natively: each
// file's socket holds one byte per buffer waiting to be dequeued (non-owners see them too, as
// on a kernel queue); an unplug closes the device's ends, which every file sees as POLLHUP,
// and every ioctl then fails with ENODEV; files opened before an unplug stay dead after the
// device comes back. Buffers live in one memfd.
#pragma once

#ifdef __cplusplus
extern "C" {
#endif

// Adds (or replaces) a device; 0 on success, -1 on a malformed spec.
int ep_v4l2_emu_configure(const char* spec);
void ep_v4l2_emu_reset(void);  // removes every device (closes their fds)
// Fault injection and counters by device path. Keys:
//   "unplug" 1: the device disappears (POLLHUP, ENODEV; open fails with ENOENT); 0: plugged back.
//   "pause" 1: no frames (the application's polls time out).
//   "delay_ms" N: each frame arrives N ms late.
//   "corrupt_next" N: the next N frames carry V4L2_BUF_FLAG_ERROR.
//   "short_next" N: the next N frames have half their bytes.
//   "timestamp_offset_us" N: added to every timestamp (to skew a colour/depth pair).
// Read-only: "frames" (filled so far), "opens" (ever), "files" (open now), "streaming".
int ep_v4l2_emu_set(const char* path, const char* key, long value);
long ep_v4l2_emu_get(const char* path, const char* key);

#ifdef __cplusplus
}
#endif
