#include "hil/stop_signal.hpp"

#include <atomic>
#include <csignal>
#include <initializer_list>

namespace trunk::sim {

namespace {

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "request_stop() runs in a signal handler");

void on_signal(int) { request_stop(); }

}  // namespace

void request_stop() { g_stop = true; }
bool stop_signalled() { return g_stop; }

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGTERM, SIGINT, SIGHUP}) sigaction(sig, &sa, nullptr);
}

}  // namespace trunk::sim
