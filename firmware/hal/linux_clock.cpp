#include "hal/linux_clock.hpp"

#include <cerrno>
#include <ctime>

namespace trunk::fw {

namespace {
constexpr uint64_t kUsPerS = 1000000u;
constexpr uint64_t kNsPerUs = 1000u;
}  // namespace

uint64_t LinuxClock::now_us() const {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * kUsPerS + static_cast<uint64_t>(ts.tv_nsec) / kNsPerUs;
}

void LinuxClock::sleep_until_us(uint64_t t_us) const {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_us / kUsPerS);
  ts.tv_nsec = static_cast<long>((t_us % kUsPerS) * kNsPerUs);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace trunk::fw
