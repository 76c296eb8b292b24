#include "sil/candump_log.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <stdexcept>

namespace trunk::sim {

CandumpLog::CandumpLog(std::string path)
    : path_(std::move(path)), tmp_path_(path_ + ".tmp-" + std::to_string(::getpid())) {
  file_ = std::fopen(tmp_path_.c_str(), "w");
  if (file_ == nullptr) throw std::runtime_error("cannot write the CAN log '" + path_ + "'");
}

CandumpLog::~CandumpLog() {
  if (file_ != nullptr) {
    std::fclose(file_);
    std::remove(tmp_path_.c_str());
  }
}

void CandumpLog::write(double time_s, const fw::CanFrame& frame) {
  const auto us = static_cast<int64_t>(std::llround(time_s * 1e6));  // whole microseconds, as candump
  std::fprintf(file_, "(%010lld.%06lld) %s %03X#", static_cast<long long>(us / 1000000),
               static_cast<long long>(us % 1000000), kSilCanInterface, static_cast<unsigned>(frame.id));
  for (uint8_t i = 0; i < frame.dlc && i < 8; ++i) std::fprintf(file_, "%02X", frame.data[i]);
  std::fputc('\n', file_);
}

void CandumpLog::commit() {
  const bool ok = std::fflush(file_) == 0 && ::fsync(::fileno(file_)) == 0;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!ok || !closed || std::rename(tmp_path_.c_str(), path_.c_str()) != 0) {
    std::remove(tmp_path_.c_str());
    throw std::runtime_error("writing the CAN log '" + path_ + "' failed");
  }
}

}  // namespace trunk::sim
