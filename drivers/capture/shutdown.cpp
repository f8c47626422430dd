#include "embodied/drivers/capture/shutdown.h"

#include <csignal>
#include <cstring>

namespace ep::drivers {
namespace {

volatile std::sig_atomic_t g_signal = 0;
volatile std::sig_atomic_t g_requested = 0;

extern "C" void on_signal(int sig) {
  if (g_requested) {
    // Second signal: the user insists; restore the default action and re-raise.
    std::signal(sig, SIG_DFL);
    std::raise(sig);
    return;
  }
  g_signal = sig;
  g_requested = 1;
}

}  // namespace

void install_shutdown_handlers() {
  struct sigaction sa;
  std::memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

bool shutdown_requested() { return g_requested != 0; }
int shutdown_signal() { return g_signal; }
void request_shutdown() { g_requested = 1; }
void reset_shutdown_for_tests() {
  g_requested = 0;
  g_signal = 0;
}

}  // namespace ep::drivers
