#include "ros/ros_process.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <thread>

#include "io/error.hpp"

extern char** environ;

namespace seqloc::ros1 {

namespace {

bool port_accepts(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return false;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

}  // namespace

int free_local_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw Error(std::string("socket: ") + std::strerror(errno));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = 0;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw Error("cannot find a free port on 127.0.0.1: " + why);
  }
  ::close(fd);
  return ntohs(a.sin_port);
}

ChildProcess::ChildProcess(const std::vector<std::string>& argv,
                           const std::map<std::string, std::string>& env, const std::string& log) {
  if (argv.empty()) throw Error("ChildProcess: no program");
  // Everything exec needs is prepared before fork (no allocation in the child).
  std::map<std::string, std::string> all;
  for (char** e = environ; *e; ++e) {
    const std::string kv = *e;
    const auto eq = kv.find('=');
    if (eq != std::string::npos) all[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  for (const auto& [k, v] : env) all[k] = v;
  std::vector<std::string> env_text;
  for (const auto& [k, v] : all) env_text.push_back(k + "=" + v);
  std::vector<char*> envp, args;
  for (auto& s : env_text) envp.push_back(s.data());
  envp.push_back(nullptr);
  std::vector<std::string> argv_copy = argv;
  for (auto& s : argv_copy) args.push_back(s.data());
  args.push_back(nullptr);
  int log_fd = -1;
  if (!log.empty()) {
    log_fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (log_fd < 0)
      throw make_error(log, std::string("cannot open the log: ") + std::strerror(errno));
  }
  const pid_t pid = ::fork();
  if (pid < 0) {
    if (log_fd >= 0) ::close(log_fd);
    throw Error(std::string("fork: ") + std::strerror(errno));
  }
  if (pid == 0) {
    ::setpgid(0, 0);  // its own process group: a signal to it reaches its children too
    if (log_fd >= 0) {
      ::dup2(log_fd, 1);
      ::dup2(log_fd, 2);
    }
    ::execvpe(args[0], args.data(), envp.data());
    _exit(127);
  }
  if (log_fd >= 0) ::close(log_fd);
  pid_ = pid;
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && !reaped_) stop(SIGINT, 5000);
}

ChildProcess::ChildProcess(ChildProcess&& o) noexcept { *this = std::move(o); }

ChildProcess& ChildProcess::operator=(ChildProcess&& o) noexcept {
  if (this != &o) {
    if (pid_ > 0 && !reaped_) stop(SIGINT, 5000);
    pid_ = o.pid_;
    status_ = o.status_;
    reaped_ = o.reaped_;
    o.pid_ = -1;
    o.reaped_ = false;
  }
  return *this;
}

bool ChildProcess::running() {
  if (pid_ <= 0 || reaped_) return false;
  int st = 0;
  const pid_t r = ::waitpid(pid_, &st, WNOHANG);
  if (r == pid_) {
    reaped_ = true;
    status_ = st;
    return false;
  }
  return true;
}

bool ChildProcess::wait_for(int ms, int& status) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
  while (running()) {
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  status = status_;
  return pid_ > 0;
}

int ChildProcess::stop(int signal, int grace_ms) {
  if (pid_ <= 0) return -1;
  if (running()) {
    ::kill(-pid_, signal);  // the process group it leads
    int st = 0;
    if (!wait_for(grace_ms, st)) {
      ::kill(-pid_, SIGKILL);
      ::waitpid(pid_, &status_, 0);
      reaped_ = true;
    }
  }
  return status_;
}

std::map<std::string, std::string> ros_environment(const std::string& master_uri,
                                                   const std::string& log_dir) {
  return {{"ROS_MASTER_URI", master_uri},
          {"ROS_IP", "127.0.0.1"},
          {"ROS_HOSTNAME", "127.0.0.1"},
          {"ROS_LOG_DIR", log_dir},
          {"ROS_HOME", log_dir}};
}

RosMaster::RosMaster(const std::string& log_dir, int port, int timeout_ms) : log_dir_(log_dir) {
  std::error_code ec;
  std::filesystem::create_directories(log_dir, ec);
  port_ = port > 0 ? port : free_local_port();
  uri_ = "http://127.0.0.1:" + std::to_string(port_) + "/";
  process_ = ChildProcess({"rosmaster", "--core", "-p", std::to_string(port_), "-w", "3"},
                          environment(), log_dir + "/rosmaster.log");
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (!port_accepts(port_)) {
    int st = 0;
    if (process_.wait_for(0, st))
      throw make_error(log_dir + "/rosmaster.log",
                       "rosmaster exited before it answered (status " + std::to_string(st) + ")");
    if (std::chrono::steady_clock::now() >= end)
      throw Error("rosmaster did not answer on 127.0.0.1:" + std::to_string(port_) + " within " +
                  std::to_string(timeout_ms) + " ms");
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

RosMaster::~RosMaster() { process_.stop(SIGINT, 5000); }

}  // namespace seqloc::ros1
