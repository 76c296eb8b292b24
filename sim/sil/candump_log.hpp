// A SIL run's CAN log in candump's -L format, one frame a line as `(SECONDS.MICROS) IFACE ID#DATA`
// (`(0001.000000) can0 080#` for a SYNC with no data), the format python-can's CanutilsLogReader and
// can-utils' canplayer / log2asc read. The frames are those on the bus, in bus order (after any bus fault),
// stamped with the run's simulated time since t = -settle: each cycle's first frame at its boundary, the
// next ones 1 us apart (what a log on the bench gives, the order kept without equal stamps).
// Written to a temporary file beside the destination and renamed over it by commit(): a run that fails
// leaves no partial log (the destructor removes the temporary).
#pragma once

#include <cstdio>
#include <string>

#include "hal/can_frame.hpp"

namespace trunk::sim {

inline constexpr const char* kSilCanInterface = "can0";

class CandumpLog {
 public:
  // Opens the temporary file; std::runtime_error naming `path` when it cannot.
  explicit CandumpLog(std::string path);
  ~CandumpLog();
  CandumpLog(const CandumpLog&) = delete;
  CandumpLog& operator=(const CandumpLog&) = delete;

  void write(double time_s, const fw::CanFrame& frame);
  // Flushes, closes and renames the log into place; std::runtime_error on a write error.
  void commit();

 private:
  std::string path_, tmp_path_;
  std::FILE* file_ = nullptr;
};

}  // namespace trunk::sim
