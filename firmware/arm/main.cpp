// The firmware image: the FirmwareNode with its CAN port over the board's UART speaking SLCAN
// (hal/slcan_port.hpp; the board acts as a CANable-style adapter, so python-can's `slcan` interface or
// the twin's PIL runner can talk to it), stepped in lockstep with the robot as the HIL firmware is
// (FirmwareNode's header): poll; step once the cycle's SYNC, HIP_FB and WINCH_FB are in; and step on
// its own after kSilence_us of target time without a cycle, so the watchdogs see a lost robot.
//
// Each step() is timed with SysTick (counts of the core clock; under QEMU's -icount shift=0 a count is
// board::kInstructionsPerSysTick instructions). On the line's `H` command the image prints one JSON
// line through semihosting — steps, SysTick counts per step (min/median/max), the stack's high-water
// mark (painted at reset) — and stops (QEMU exits 0).
#include <cstdint>
#include <new>

#include "app/firmware_node.hpp"
#include "board.hpp"
#include "decimal_text.hpp"
#include "hal/slcan_port.hpp"

// The key page (cortex_m4f.ld): the published test key in the image as built; a robot's flashing writes
// its own (README, "Keys").
namespace trunk::board {
__attribute__((section(".robot_key"), used)) const uint8_t robot_key_page[16] = {
    0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6, 0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3c};
}

namespace {

using trunk::fw::FirmwareConfig;
using trunk::fw::FirmwareNode;
using trunk::fw::SerialLink;
using trunk::fw::SlcanPort;
namespace board = trunk::board;

// Target time without a cycle after which the node steps on its own (the HIL firmware's default).
constexpr uint64_t kSilence_us = 1000000;
constexpr uint64_t kSilence_counts = kSilence_us * (board::kCoreClock_Hz / 1000000u);

class Uart0Link final : public SerialLink {
 public:
  bool read_byte(uint8_t& out) override {
    if ((board::uart0().state & board::kUartStateRxFull) == 0u) return false;
    out = static_cast<uint8_t>(board::uart0().data);
    return true;
  }
  bool write_byte(uint8_t byte) override {
    if ((board::uart0().state & board::kUartStateTxFull) != 0u) return false;
    board::uart0().data = byte;
    return true;
  }
  // Objects of this class live in static storage and are never deleted: a class-specific
  // deallocation function keeps a virtual destructor from pulling in the global operator delete.
  static void operator delete(void*) {}
};

// SysTick counts per step: exact min/max, median from a histogram (steps above its range counted apart).
class StepStats {
 public:
  static constexpr uint32_t kBins = 2048;
  void add(uint32_t counts) {
    if (steps_ == 0 || counts < min_) min_ = counts;
    if (counts > max_) max_ = counts;
    if (counts < kBins) {
      ++hist_[counts];
    } else {
      ++above_;
    }
    ++steps_;
  }
  uint32_t steps() const { return steps_; }
  uint32_t min() const { return min_; }
  uint32_t max() const { return max_; }
  // The lower median; kBins when it lies above the histogram.
  uint32_t median() const {
    uint32_t seen = 0;
    for (uint32_t b = 0; b < kBins; ++b) {
      seen += hist_[b];
      if (2u * seen >= steps_ && steps_ > 0) return b;
    }
    return kBins;
  }

 private:
  uint32_t hist_[kBins] = {};
  uint32_t above_ = 0, steps_ = 0, min_ = 0, max_ = 0;
};

// Static storage, constructed in main() and never destroyed: no static constructors/destructors,
// no __cxa_atexit, no guard variables.
alignas(Uart0Link) unsigned char g_link_storage[sizeof(Uart0Link)];
alignas(SlcanPort) unsigned char g_port_storage[sizeof(SlcanPort)];
alignas(FirmwareNode) unsigned char g_node_storage[sizeof(FirmwareNode)];
StepStats g_stats;

void out_uint(uint64_t v) {
  char buf[board::kDecimalTextSize];
  board::semihost_write(board::decimal_text(v, buf));
}

void field(const char* name, uint64_t value, bool last = false) {
  board::semihost_write("\"");
  board::semihost_write(name);
  board::semihost_write("\": ");
  out_uint(value);
  board::semihost_write(last ? "}\n" : ", ");
}

void report(const FirmwareNode& node, const SlcanPort& port) {
  board::semihost_write("{\"target_report\": 1, ");
  field("steps", g_stats.steps());
  field("step_systick_min", g_stats.min());
  field("step_systick_median", g_stats.median());
  field("step_systick_max", g_stats.max());
  field("instructions_per_systick", board::kInstructionsPerSysTick);
  field("stack_high_water_bytes", board::stack_high_water_bytes());
  field("stack_bytes", board::stack_size_bytes());
  field("firmware_state", static_cast<uint64_t>(node.state()));
  field("fault_flags", node.telemetry().fault_flags);
  field("rx_rejected", node.telemetry().rx.rejected);
  field("frames_in", port.counters().frames_in);
  field("frames_out", port.counters().frames_out);
  field("lines_refused", port.counters().lines_refused);
  field("rx_overflows", port.counters().rx_overflows, true);
}

}  // namespace

int main() {
  board::systick_start();
  board::uart0_start();
  Uart0Link* link = new (g_link_storage) Uart0Link();
  SlcanPort* port = new (g_port_storage) SlcanPort(*link, SlcanPort::Role::Adapter);
  FirmwareConfig config;
  for (size_t i = 0; i < config.auth.key.size(); ++i) config.auth.key[i] = board::robot_key_page[i];
  FirmwareNode* node = new (g_node_storage) FirmwareNode(config, *port);
  node->init(board::emulated_boot_nonce());

  uint64_t now = 0;  // SysTick counts since start-up
  uint64_t last_step = 0;
  uint32_t last_reading = board::systick_now();
  for (;;) {
    port->service();
    if (port->halt_requested() && port->tx_idle()) break;
    node->poll();
    const uint32_t reading = board::systick_now();
    now += board::systick_elapsed(last_reading, reading);
    last_reading = reading;
    if (node->cycle_ready() || now - last_step >= kSilence_counts) {
      const uint32_t t0 = board::systick_now();
      node->step();
      const uint32_t t1 = board::systick_now();
      g_stats.add(board::systick_elapsed(t0, t1));
      last_step = now;
    }
  }
  report(*node, *port);
  board::semihost_exit(true);
}
