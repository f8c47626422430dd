// Clean shutdown on SIGINT / SIGTERM: the handler only sets a flag (async-signal-safe); the
// capture thread and the consumer poll it between frames (every wait in the loop is bounded)
// and the program flushes its outputs before it exits. A second signal ends the process at once.
#pragma once

namespace ep::drivers {

// Installs the handlers (no SA_RESTART, so blocking calls return EINTR and the loop re-checks).
void install_shutdown_handlers();
bool shutdown_requested();
int shutdown_signal();     // the signal that asked, 0 if none
void request_shutdown();   // the same, from code (tests, end of input)
void reset_shutdown_for_tests();

}  // namespace ep::drivers
