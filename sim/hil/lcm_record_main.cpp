// trunk-lcm-record: records LCM traffic to an LCM log file (lcm-logger's format) without losing a message
// to a slow writer.
//   trunk-lcm-record [-l URL] [-c REGEX] FILE      stops on SIGINT/SIGTERM/SIGHUP; FILE appears when complete
//
// Why not lcm-logger: it keeps LCM's default of 30 queued messages per subscription, so a logger held up
// for longer than 30 messages (a loaded, emulated machine) silently drops the rest although the socket
// held them (measured: 31 of 500 kept while the logger was stopped for 0.3 s; no UDP counter moves). Here
// the subscription's queue is unbounded, and the backlog is written out before the program ends.
// The log is written to FILE.part and renamed to FILE once closed: an existing FILE is never truncated by
// a recording that fails. Exit status: 0 recorded, 1 LCM or file error, 2 bad options.
#include <lcm/lcm-cpp.hpp>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <optional>
#include <string>

#include "hil/stop_signal.hpp"

namespace {

class Recorder {
 public:
  explicit Recorder(lcm::LogFile& log) : log_(log) {}

  void on_message(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    lcm::LogEvent ev;
    ev.eventnum = count_;
    ev.timestamp = rbuf->recv_utime;  // the receive time, as lcm-logger writes it
    ev.channel = channel;
    ev.datalen = static_cast<int32_t>(rbuf->data_size);
    ev.data = rbuf->data;
    if (log_.writeEvent(&ev) != 0) write_failed_ = true;
    ++count_;
  }
  int64_t count() const { return count_; }
  bool write_failed() const { return write_failed_; }

 private:
  lcm::LogFile& log_;
  int64_t count_ = 0;
  bool write_failed_ = false;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Records LCM traffic to an LCM log file (lcm-logger's format), losing no message to a slow "
               "writer. Stops on SIGINT, SIGTERM or SIGHUP after writing out what was received.",
               "trunk-lcm-record"};
  std::string path, url, channel = ".*";
  int flush_ms = 100;
  app.add_option("file", path, "the log file (written as FILE.part, renamed when complete)")->required();
  app.add_option("-l,--lcm-url", url, "LCM URL (default: LCM_DEFAULT_URL, else LCM's default)");
  app.add_option("-c,--channel", channel, "channel regular expression (default .*)");
  app.add_option("--flush-ms", flush_ms, "flush the file every MS milliseconds (default 100)")
      ->check(CLI::Range(1, 60000));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::fprintf(stderr, "trunk-lcm-record: error: %s\n", e.what());
    return 2;
  }

  trunk::sim::install_stop_handlers();

  lcm::LCM bus(url);
  if (!bus.good()) {
    std::fprintf(stderr, "trunk-lcm-record: error: cannot open LCM (%s)\n", url.empty() ? "default URL" : url.c_str());
    return 1;
  }
  const std::string part = path + ".part";
  std::optional<lcm::LogFile> log;
  log.emplace(part, "w");
  if (!log->good()) {
    std::fprintf(stderr, "trunk-lcm-record: error: cannot write %s: %s\n", part.c_str(), std::strerror(errno));
    return 1;
  }
  Recorder recorder(*log);
  lcm::Subscription* sub = bus.subscribe(channel, &Recorder::on_message, &recorder);
  if (sub == nullptr) {
    std::fprintf(stderr, "trunk-lcm-record: error: cannot subscribe to '%s'\n", channel.c_str());
    return 1;
  }
  sub->setQueueCapacity(0);  // unbounded: LCM keeps every message until it is written

  while (!trunk::sim::stop_signalled() && !recorder.write_failed()) {
    if (bus.handleTimeout(flush_ms) < 0) break;
    std::fflush(log->getFilePtr());
  }
  // The backlog: every message already received, until the bus has been quiet for 50 ms.
  while (!recorder.write_failed() && bus.handleTimeout(50) > 0) {
  }
  bus.unsubscribe(sub);
  const bool flushed = std::fflush(log->getFilePtr()) == 0;
  log.reset();  // closes the file before the rename
  if (recorder.write_failed() || !flushed) {
    std::fprintf(stderr, "trunk-lcm-record: error: writing %s failed; the partial log stays there\n", part.c_str());
    return 1;
  }
  if (std::rename(part.c_str(), path.c_str()) != 0) {
    std::fprintf(stderr, "trunk-lcm-record: error: cannot rename %s to %s: %s\n", part.c_str(), path.c_str(),
                 std::strerror(errno));
    return 1;
  }
  std::fprintf(stderr, "trunk-lcm-record: %lld messages to %s\n", static_cast<long long>(recorder.count()),
               path.c_str());
  return 0;
}
