#include "pil/pil_runner.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hal/slcan_port.hpp"
#include "sil/host_authenticator.hpp"
#include "sil/host_command.hpp"
#include "sil/twin_cycle.hpp"
#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace trunk::sim {
namespace {

std::atomic<bool> g_stop{false};

[[noreturn]] void fail(const std::string& what) { throw std::runtime_error(what); }

// A SerialLink over a connected stream socket, buffered both ways, never blocking.
class SocketLink final : public fw::SerialLink {
 public:
  explicit SocketLink(int fd) : fd_(fd) {}
  bool read_byte(uint8_t& out) override {
    if (in_pos_ == in_.size()) {
      in_.resize(4096);
      const ssize_t n = ::recv(fd_, in_.data(), in_.size(), MSG_DONTWAIT);
      if (n <= 0) {
        if (n == 0) closed_ = true;
        in_.clear();
        in_pos_ = 0;
        return false;
      }
      in_.resize(static_cast<size_t>(n));
      in_pos_ = 0;
    }
    out = in_[in_pos_++];
    return true;
  }
  bool write_byte(uint8_t byte) override {
    out_.push_back(byte);
    return true;
  }
  // Writes what is queued (blocking: the target reads as fast as it runs).
  void flush() {
    size_t done = 0;
    while (done < out_.size()) {
      const ssize_t n = ::send(fd_, out_.data() + done, out_.size() - done, MSG_NOSIGNAL);
      if (n < 0) {
        if (errno == EINTR) continue;
        fail(std::string("PIL: writing to the target's UART failed: ") + std::strerror(errno));
      }
      done += static_cast<size_t>(n);
    }
    out_.clear();
  }
  bool closed() const { return closed_; }

 private:
  int fd_;
  std::vector<uint8_t> in_, out_;
  size_t in_pos_ = 0;
  bool closed_ = false;
};

// The emulator process: started with its UART on our socket and its stdout (semihosting) on a pipe;
// killed if still running when this object goes (and by the kernel if this process dies).
class Qemu {
 public:
  Qemu(const PilConfig& c, const std::string& socket_path) {
    command_ = {c.qemu, "-M", "mps2-an386", "-nographic", "-monitor", "none",
                "-semihosting-config", "enable=on,target=native",
                // the clock by instruction count (SysTick deterministic); never idle-sleep
                "-icount", "shift=0,sleep=off",
                "-serial", "unix:" + socket_path, "-kernel", c.image};
    for (const auto& a : command_) text_ += (text_.empty() ? "" : " ") + a;
    int out[2];
    if (::pipe2(out, O_CLOEXEC) != 0) fail("PIL: pipe failed");
    const pid_t parent = ::getpid();
    pid_ = ::fork();
    if (pid_ < 0) fail("PIL: fork failed");
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (::getppid() != parent) _exit(127);
      ::dup2(out[1], STDOUT_FILENO);  // QEMU prints semihosting output on one of them
      ::dup2(out[1], STDERR_FILENO);
      std::vector<char*> argv;
      for (auto& a : command_) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execvp(argv[0], argv.data());
      std::fprintf(stderr, "PIL: cannot run %s: %s\n", argv[0], std::strerror(errno));
      _exit(127);
    }
    ::close(out[1]);
    stdout_fd_ = out[0];
  }
  ~Qemu() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (stdout_fd_ >= 0) ::close(stdout_fd_);
  }
  Qemu(const Qemu&) = delete;
  Qemu& operator=(const Qemu&) = delete;

  // True once the process has exited (status in exit_status()).
  bool exited() {
    if (pid_ <= 0) return true;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      exit_status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      return true;
    }
    return false;
  }
  int exit_status() const { return exit_status_; }
  // Everything the target printed so far (non-blocking).
  const std::string& output() {
    char buf[4096];
    for (;;) {
      pollfd p{stdout_fd_, POLLIN, 0};
      if (::poll(&p, 1, 0) <= 0) break;
      const ssize_t n = ::read(stdout_fd_, buf, sizeof buf);
      if (n <= 0) break;
      output_.append(buf, static_cast<size_t>(n));
    }
    return output_;
  }
  const std::string& text() const { return text_; }

 private:
  std::vector<std::string> command_;
  std::string text_;
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  int exit_status_ = -1;
  std::string output_;
};

class ListenSocket {
 public:
  ListenSocket() {
    char dir_template[] = "/tmp/trunk-pil-XXXXXX";
    if (::mkdtemp(dir_template) == nullptr) fail("PIL: cannot make a temporary directory");
    dir_ = dir_template;
    path_ = dir_ + "/uart.sock";
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", path_.c_str());
    if (fd_ < 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd_, 1) != 0) {
      fail("PIL: cannot listen on " + path_);
    }
  }
  ~ListenSocket() {
    if (conn_ >= 0) ::close(conn_);
    if (fd_ >= 0) ::close(fd_);
    ::unlink(path_.c_str());
    ::rmdir(dir_.c_str());
  }
  ListenSocket(const ListenSocket&) = delete;
  ListenSocket& operator=(const ListenSocket&) = delete;
  const std::string& path() const { return path_; }
  int accept_within(Qemu& qemu, double seconds) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < deadline && !g_stop) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) > 0) {
        conn_ = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
        if (conn_ >= 0) return conn_;
      }
      if (qemu.exited()) fail("PIL: QEMU exited (status " + std::to_string(qemu.exit_status()) + ") before "
                              "connecting its UART: " + qemu.output());
    }
    fail("PIL: QEMU did not connect its UART within " + std::to_string(static_cast<int>(seconds)) + " s");
  }

 private:
  std::string dir_, path_;
  int fd_ = -1, conn_ = -1;
};

// The firmware's FW_STATUS as the host sees it.
struct FirmwareView {
  bool status_seen = false;
  uint8_t state = 0, cmd_result = 0;
  HostAuthenticator* auth = nullptr;  // hears FW_AUTH (the target's boot nonce and counter)
  void on_frame(const fw::CanFrame& f) {
    if (auth != nullptr) auth->observe(f);
    if (f.id != can::meta::kFwStatus.frame_id || f.dlc != can::meta::kFwStatus.dlc) return;
    trunk_can_fw_status_t s{};
    trunk_can_fw_status_unpack(&s, f.data, f.dlc);
    status_seen = true;
    state = s.state;
    cmd_result = s.cmd_result;
  }
};

// A CanPort that shows the twin's nodes every frame and the host the firmware's status.
class WatchedPort final : public fw::CanPort {
 public:
  WatchedPort(fw::CanPort& inner, FirmwareView& view) : inner_(inner), view_(view) {}
  fw::CanStatus send(const fw::CanFrame& frame) override { return inner_.send(frame); }
  fw::CanStatus receive(fw::CanFrame& out) override {
    const fw::CanStatus s = inner_.receive(out);
    if (s == fw::CanStatus::Ok) view_.on_frame(out);
    return s;
  }

 private:
  fw::CanPort& inner_;
  FirmwareView& view_;
};

uint64_t field(const nlohmann::json& j, const char* name) {
  if (!j.contains(name) || !j[name].is_number_unsigned()) fail(std::string("PIL: the target's report lacks ") + name);
  return j[name].get<uint64_t>();
}

PilTargetReport parse_report(const std::string& output) {
  PilTargetReport r;
  const size_t at = output.find("{\"target_report\"");
  if (at == std::string::npos) return r;
  const size_t end = output.find('\n', at);
  r.raw = output.substr(at, end == std::string::npos ? std::string::npos : end - at);
  const nlohmann::json j = nlohmann::json::parse(r.raw, nullptr, false);
  if (j.is_discarded()) fail("PIL: the target's report is not JSON: " + r.raw);
  r.received = true;
  r.steps = field(j, "steps");
  r.step_systick_min = field(j, "step_systick_min");
  r.step_systick_median = field(j, "step_systick_median");
  r.step_systick_max = field(j, "step_systick_max");
  r.instructions_per_systick = field(j, "instructions_per_systick");
  r.stack_high_water_bytes = field(j, "stack_high_water_bytes");
  r.stack_bytes = field(j, "stack_bytes");
  r.firmware_state = field(j, "firmware_state");
  r.fault_flags = field(j, "fault_flags");
  r.rx_rejected = field(j, "rx_rejected");
  r.frames_in = field(j, "frames_in");
  r.frames_out = field(j, "frames_out");
  r.lines_refused = field(j, "lines_refused");
  r.rx_overflows = field(j, "rx_overflows");
  return r;
}

}  // namespace

void pil_request_stop() { g_stop = true; }

PilResult run_pil(const PilConfig& config) {
  // The image's own configuration first: a rate it does not run makes every other check moot.
  if (config.sil.firmware.control_period_us != fw::FirmwareConfig{}.control_period_us ||
      config.sil.firmware.hip_pd.torque_limit_Nm != fw::FirmwareConfig{}.hip_pd.torque_limit_Nm) {
    throw std::invalid_argument("PIL runs the image's own firmware configuration (1 kHz, no torque limit)");
  }
  validate_sil_config(config.sil);
  if (config.image.empty() || ::access(config.image.c_str(), R_OK) != 0) {
    throw std::invalid_argument("the firmware image '" + config.image + "' cannot be read (build first)");
  }
  const auto t0 = std::chrono::steady_clock::now();
  PilResult out;
  ListenSocket listener;
  Qemu qemu(config, listener.path());
  out.qemu_command = qemu.text();
  const int fd = listener.accept_within(qemu, 30.0);
  SocketLink link(fd);
  fw::SlcanPort slcan(link, fw::SlcanPort::Role::Host);
  HostAuthenticator host_auth(config.sil.host_key);
  FirmwareView view;
  view.auth = &host_auth;
  WatchedPort port(slcan, view);
  slcan.send_command("O");

  TwinCycle robot(config.sil.twin, sil_nodes_config(config.sil), port);
  const int64_t start_cycle = config.sil.twin.settle_cycles();
  const auto wait = std::chrono::duration<double>(config.wait_s);
  while (!robot.finished()) {
    if (g_stop) fail("PIL: stopped by a signal");
    const bool starting = robot.cycle() == start_cycle;
    // As the SIL host does: the Arm ahead of the Start by the minimum interval, each with its HOST_AUTH.
    const bool arming = robot.cycle() == start_cycle - arm_lead_cycles(config.sil);
    if (arming || starting) {
      const HostCommandArgs args = arming ? HostCommandArgs{HostCommand::Arm}
                                          : HostCommandArgs{HostCommand::Start, config.sil.k_low_Nm_rad,
                                                            config.sil.twin.ts_s, config.sil.k_high_Nm_rad};
      fw::CanFrame frame{}, tag{};
      if (!make_host_command(args, arming ? 0 : 1, frame)) {
        throw std::invalid_argument("K_low, Ts or K_high cannot be encoded in HOST_CMD (see the DBC's ranges)");
      }
      if (!host_auth.sign(frame, tag)) fail("PIL: no FW_AUTH heard from the target before the Arm");
      slcan.send(frame);
      slcan.send(tag);
      view.status_seen = false;
    }
    robot.send_cycle_frames();
    while (slcan.service()) {
    }
    link.flush();
    const auto deadline = std::chrono::steady_clock::now() + wait;
    for (;;) {
      robot.poll();
      if (robot.commands_complete()) break;
      if (g_stop) fail("PIL: stopped by a signal");
      if (link.closed() || qemu.exited()) fail("PIL: the target went away at cycle " + std::to_string(robot.cycle()));
      if (std::chrono::steady_clock::now() > deadline) {
        fail("PIL: no HIP_CMD/WINCH_CMD from the target within " + std::to_string(config.wait_s) + " s at cycle " +
             std::to_string(robot.cycle()));
      }
      pollfd p{fd, POLLIN, 0};
      ::poll(&p, 1, 20);
      slcan.service();
    }
    if (starting && (!view.status_seen || view.cmd_result != 0 ||
                     view.state != static_cast<uint8_t>(fw::NodeState::Running))) {
      throw std::invalid_argument("the target's firmware refused the START command (CmdResult " +
                                  std::to_string(view.cmd_result) + ")");
    }
    robot.step();
  }
  // The last cycle's remaining frames (FW_STATUS, HB_FW), then the end of the session.
  slcan.send_command("H");
  while (slcan.service()) {
  }
  link.flush();
  const auto end_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!qemu.exited()) {
    if (g_stop || std::chrono::steady_clock::now() > end_deadline) fail("PIL: the target did not halt on H");
    pollfd p{fd, POLLIN, 0};
    ::poll(&p, 1, 20);
    slcan.service();
    robot.poll();
  }
  out.target = parse_report(qemu.output());
  if (qemu.exit_status() != 0 || !out.target.received) {
    fail("PIL: the target ended with status " + std::to_string(qemu.exit_status()) + " without its report: " +
         qemu.output());
  }
  out.host_refusals = slcan.counters().refusals_in;
  SilResult& r = out.sil;
  r.run = robot.twin().result();
  r.cycles = robot.cycle();
  r.firmware_state = fw::to_string(static_cast<fw::NodeState>(out.target.firmware_state));
  r.firmware_faults = static_cast<uint16_t>(out.target.fault_flags);
  r.firmware_rx.rejected = static_cast<uint32_t>(out.target.rx_rejected);
  r.nodes = robot.nodes().counters();
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace trunk::sim
