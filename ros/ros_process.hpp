#pragma once
// Child processes for the ROS tests and `seqloc bench ros`: a ROS master (Debian's
// rosmaster --core) on 127.0.0.1 on a free port, and other programs (seqloc_node, rosbag
// play) pointed at it. Each is stopped (SIGINT, then SIGKILL after a grace period) by its
// destructor, so a failing test leaves nothing running.
#include <sys/types.h>

#include <map>
#include <string>
#include <vector>

namespace seqloc::ros1 {

// A TCP port on 127.0.0.1 that was free a moment ago (bound to port 0, then released).
int free_local_port();

class ChildProcess {
 public:
  ChildProcess() = default;
  // Starts `argv` (argv[0] a path, or a name looked up in PATH) with `env` added to this
  // process's environment; stdout and stderr go to `log` (appended) when it is not empty.
  ChildProcess(const std::vector<std::string>& argv, const std::map<std::string, std::string>& env,
               const std::string& log = "");
  ~ChildProcess();
  ChildProcess(ChildProcess&& o) noexcept;
  ChildProcess& operator=(ChildProcess&& o) noexcept;
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  bool running();
  // Sends `signal`, waits up to `grace_ms` for the exit, then SIGKILL. Returns the exit
  // status as waitpid gives it (-1 when not started).
  int stop(int signal, int grace_ms);
  // Waits up to `ms` for the process to end by itself; true when it did (status in `status`).
  bool wait_for(int ms, int& status);

 private:
  pid_t pid_ = -1;
  int status_ = -1;
  bool reaped_ = false;
};

// The environment a ROS program needs to find this master and stay on localhost.
std::map<std::string, std::string> ros_environment(const std::string& master_uri,
                                                   const std::string& log_dir);

class RosMaster {
 public:
  // Starts rosmaster --core on 127.0.0.1:port (a free port when 0) and waits until it answers
  // (up to `timeout_ms`); throws seqloc::Error naming what went wrong. Logs go to log_dir.
  explicit RosMaster(const std::string& log_dir, int port = 0, int timeout_ms = 15000);
  ~RosMaster();
  const std::string& uri() const { return uri_; }
  int port() const { return port_; }
  std::map<std::string, std::string> environment() const { return ros_environment(uri_, log_dir_); }

 private:
  std::string log_dir_, uri_;
  int port_ = 0;
  ChildProcess process_;
};

}  // namespace seqloc::ros1
