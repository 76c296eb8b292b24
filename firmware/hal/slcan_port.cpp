#include "hal/slcan_port.hpp"

namespace trunk::fw {

CanStatus SlcanPort::send(const CanFrame& frame) {
  if (!open_) return CanStatus::Closed;
  if (!is_valid_frame(frame)) return CanStatus::InvalidFrame;
  if (tx_count_ == kQueueFrames) return CanStatus::WouldBlock;
  tx_[(tx_head_ + tx_count_) % kQueueFrames] = frame;
  ++tx_count_;
  return CanStatus::Ok;
}

CanStatus SlcanPort::receive(CanFrame& out) {
  if (rx_count_ == 0) return open_ ? CanStatus::WouldBlock : CanStatus::Closed;
  out = rx_[rx_head_];
  rx_head_ = (rx_head_ + 1) % kQueueFrames;
  --rx_count_;
  return CanStatus::Ok;
}

void SlcanPort::answer(char c) {
  if (role_ != Role::Adapter) return;
  if (pending_len_ < sizeof pending_) pending_[pending_len_++] = c;
}

void SlcanPort::answer_text(const char* text) {
  for (size_t i = 0; text[i] != '\0'; ++i) answer(text[i]);
}

bool SlcanPort::send_command(const char* command) {
  size_t n = 0;
  while (command[n] != '\0') ++n;
  if (pending_len_ + n + 1 > sizeof pending_) return false;
  for (size_t i = 0; i < n; ++i) pending_[pending_len_++] = command[i];
  pending_[pending_len_++] = kSlcanEnd;
  return true;
}

void SlcanPort::on_line() {
  if (role_ == Role::Host && (line_len_ == 0 || line_[0] != 't')) {
    ++counters_.answers_in;  // an empty line is the CR answering a command
    return;
  }
  if (line_len_ == 0) return;  // a lone CR: adapters ignore it
  const char c = line_[0];
  if (c == 't') {
    CanFrame f{};
    if (!slcan_parse_frame(line_, line_len_, f) || !open_) {
      refuse();
      return;
    }
    if (rx_count_ == kQueueFrames) {
      ++counters_.rx_overflows;
      return;
    }
    rx_[(rx_head_ + rx_count_) % kQueueFrames] = f;
    ++rx_count_;
    ++counters_.frames_in;
    return;
  }
  const bool bare = line_len_ == 1;
  if (c == 'O' && bare) {
    open_ = true;
  } else if (c == 'C' && bare) {
    open_ = false;
    rx_count_ = 0;
    tx_count_ = 0;
  } else if (c == 'S' && line_len_ == 2 && line_[1] >= '0' && line_[1] <= '8' && !open_) {
    // bit rate: the emulated line has none to set
  } else if (c == 'V' && bare) {
    answer_text("V1011");
  } else if (c == 'N' && bare) {
    answer_text("NTRK");
  } else if (c == 'F' && bare) {
    answer_text(counters_.rx_overflows > 0 ? "F08" : "F00");  // bit 3: data overrun
  } else if (c == 'H' && bare) {
    halt_ = true;
  } else {
    refuse();
    return;
  }
  answer(kSlcanEnd);
}

bool SlcanPort::load_next_tx_line() {
  if (pending_len_ > 0) {
    for (size_t i = 0; i < pending_len_; ++i) tx_line_[i] = pending_[i];
    tx_len_ = pending_len_;
    pending_len_ = 0;
  } else if (tx_count_ > 0) {
    tx_len_ = slcan_encode(tx_[tx_head_], tx_line_);
    tx_head_ = (tx_head_ + 1) % kQueueFrames;
    --tx_count_;
    ++counters_.frames_out;
  } else {
    return false;
  }
  tx_pos_ = 0;
  return true;
}

bool SlcanPort::service() {
  bool moved = false;
  uint8_t b = 0;
  for (size_t n = 0; n < kMaxBytesPerService && link_->read_byte(b); ++n) {
    moved = true;
    if (role_ == Role::Host && b == static_cast<uint8_t>(kSlcanRefused)) {
      ++counters_.answers_in;
      ++counters_.refusals_in;
      continue;
    }
    if (b == static_cast<uint8_t>(kSlcanEnd)) {
      if (discarding_) {
        discarding_ = false;
        refuse();
      } else {
        on_line();
      }
      line_len_ = 0;
      continue;
    }
    if (discarding_) continue;
    if (line_len_ == kSlcanMaxLine) {
      discarding_ = true;
      line_len_ = 0;
      continue;
    }
    line_[line_len_++] = static_cast<char>(b);
  }
  for (;;) {
    if (tx_pos_ == tx_len_ && !load_next_tx_line()) break;
    if (!link_->write_byte(static_cast<uint8_t>(tx_line_[tx_pos_]))) break;
    ++tx_pos_;
    moved = true;
  }
  return moved;
}

}  // namespace trunk::fw
