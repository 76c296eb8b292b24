// The smallest honest firmware image: a FirmwareNode over a stub CAN port, stepped from the
// SysTick interrupt's tick. The stub stands for the CAN peripheral's driver: frames come from and
// go to memory mailboxes (volatile, so nothing is optimised away), so everything the node does
// with a frame is linked in and the size report covers the real firmware.
#include <cstdint>
#include <new>

#include "app/firmware_node.hpp"

namespace {

using trunk::fw::CanFrame;
using trunk::fw::CanPort;
using trunk::fw::CanStatus;
using trunk::fw::FirmwareConfig;
using trunk::fw::FirmwareNode;

struct Mailbox {
  volatile uint32_t id;
  volatile uint8_t dlc;
  volatile uint8_t data[8];
  volatile uint8_t full;
};

Mailbox g_rx;
Mailbox g_tx;
volatile uint32_t g_tick;

class StubCanPort final : public CanPort {
 public:
  CanStatus send(const CanFrame& frame) override {
    if (g_tx.full != 0u) return CanStatus::WouldBlock;
    g_tx.id = frame.id;
    g_tx.dlc = frame.dlc;
    for (int i = 0; i < 8; ++i) g_tx.data[i] = frame.data[i];
    g_tx.full = 1u;
    return CanStatus::Ok;
  }
  CanStatus receive(CanFrame& out) override {
    if (g_rx.full == 0u) return CanStatus::WouldBlock;
    out.id = g_rx.id;
    out.dlc = g_rx.dlc;
    for (int i = 0; i < 8; ++i) out.data[i] = g_rx.data[i];
    g_rx.full = 0u;
    return CanStatus::Ok;
  }
  // Objects of this class live in static storage and are never deleted: a class-specific
  // deallocation function keeps the virtual destructor from pulling in the global operator delete.
  static void operator delete(void*) {}
};

// Static storage, constructed in main() and never destroyed: no static constructors/destructors,
// no __cxa_atexit, no guard variables.
alignas(StubCanPort) unsigned char g_port_storage[sizeof(StubCanPort)];
alignas(FirmwareNode) unsigned char g_node_storage[sizeof(FirmwareNode)];

}  // namespace

extern "C" void SysTick_Handler() { g_tick = g_tick + 1u; }

int main() {
  CanPort* port = new (g_port_storage) StubCanPort();
  FirmwareNode* node = new (g_node_storage) FirmwareNode(FirmwareConfig{}, *port);
  node->init();
  uint32_t last = g_tick;
  for (;;) {
    while (g_tick == last) {
      __asm volatile("wfi");
    }
    last = g_tick;
    node->poll();
    node->step();
  }
}
