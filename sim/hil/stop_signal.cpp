#include "hil/stop_signal.hpp"

#include <atomic>

namespace trunk::sim {

namespace {

std::atomic<bool> g_stop{false};

}  // namespace

void request_stop() { g_stop = true; }
bool stop_signalled() { return g_stop; }

}  // namespace trunk::sim
