#include "pipeline_stage.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>

#ifndef NANOPRESS_SOURCE_DIR
#define NANOPRESS_SOURCE_DIR "."
#endif

namespace fs = std::filesystem;

namespace nanopress::cli {

void ContentHash::mix(const char* data, std::size_t size) {
  for (std::size_t i = 0; i < size; ++i) {
    state_ ^= static_cast<unsigned char>(data[i]);
    state_ *= 1099511628211ull;
  }
}

ContentHash& ContentHash::add(const std::string& text) {
  // the length first, so that ("ab","c") and ("a","bc") differ
  const std::string len = std::to_string(text.size()) + ":";
  mix(len.data(), len.size());
  mix(text.data(), text.size());
  return *this;
}

ContentHash& ContentHash::add_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read '" + path + "'");
  add(fs::path(path).filename().string());
  std::vector<char> buffer(1 << 16);
  std::uint64_t total = 0;
  while (in) {
    in.read(buffer.data(), std::streamsize(buffer.size()));
    mix(buffer.data(), std::size_t(in.gcount()));
    total += std::uint64_t(in.gcount());
  }
  return add(std::to_string(total));
}

ContentHash& ContentHash::add_tree(const std::string& directory) {
  std::vector<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(directory))
    if (e.is_regular_file()) files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  for (const std::string& f : files) {
    add(fs::relative(f, directory).string());
    add_file(f);
  }
  return *this;
}

std::string ContentHash::hex() const {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(state_));
  return buf;
}

void run_logged(const std::vector<std::string>& argv, const std::string& log_path, Verbosity verbosity) {
  std::ofstream log(log_path, std::ios::app);
  if (!log) throw std::runtime_error("cannot write the log '" + log_path + "'");
  std::string command;
  for (const std::string& a : argv) command += (command.empty() ? "" : " ") + (a.find(' ') == std::string::npos ? a : "'" + a + "'");
  log << "$ " << command << '\n';
  log.flush();
  if (verbosity == Verbosity::verbose) std::cout << "  $ " << command << std::endl;

  int pipe_fd[2];
  if (pipe(pipe_fd) != 0) throw std::runtime_error("pipe() failed: " + std::string(std::strerror(errno)));
  std::cout.flush();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork() failed: " + std::string(std::strerror(errno)));
  if (pid == 0) {
    dup2(pipe_fd[1], STDOUT_FILENO);
    dup2(pipe_fd[1], STDERR_FILENO);
    close(pipe_fd[0]);
    close(pipe_fd[1]);
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    std::fprintf(stderr, "cannot execute %s: %s\n", args[0], std::strerror(errno));
    _exit(127);
  }
  close(pipe_fd[1]);
  // Keep the last lines, so a failure can be explained without opening the log.
  std::vector<std::string> tail;
  std::string partial;
  char buffer[4096];
  for (;;) {
    const ssize_t n = read(pipe_fd[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    log.write(buffer, n);
    log.flush();
    if (verbosity != Verbosity::quiet) {
      std::cout.write(buffer, n);
      std::cout.flush();
    }
    partial.append(buffer, std::size_t(n));
    std::size_t nl;
    while ((nl = partial.find('\n')) != std::string::npos) {
      tail.push_back(partial.substr(0, nl));
      partial.erase(0, nl + 1);
      if (tail.size() > 8) tail.erase(tail.begin());
    }
  }
  close(pipe_fd[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return;
  std::ostringstream msg;
  msg << "command failed (" << (WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                                  : "killed by signal " + std::to_string(WTERMSIG(status)))
      << "): " << command << "\n  log: " << log_path;
  if (!partial.empty()) tail.push_back(partial);
  for (const std::string& line : tail) msg << "\n  | " << line;
  throw std::runtime_error(msg.str());
}

namespace {

std::string hash_file(const Stage& s) { return s.directory + "/stage.hash"; }

std::string read_all(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

bool stage_up_to_date(const Stage& stage) {
  if (!fs::exists(hash_file(stage))) return false;
  if (read_all(hash_file(stage)) != stage.hash + "\n") return false;
  for (const std::string& out : stage.outputs)
    if (!fs::exists(out)) return false;
  return true;
}

StageResult run_stage(const Stage& stage, bool force) {
  StageResult r{stage.name, stage.hash, false, 0.0};
  if (!force && stage_up_to_date(stage)) return r;
  // Results of an older input set must not survive next to the new ones.
  fs::remove_all(stage.directory);
  fs::create_directories(stage.directory);
  const auto t0 = std::chrono::steady_clock::now();
  stage.work(stage.directory + "/log.txt");
  for (const std::string& out : stage.outputs)
    if (!fs::exists(out)) throw std::runtime_error("stage '" + stage.name + "' finished without writing '" + out + "'");
  write_file_atomically(hash_file(stage), stage.hash + "\n");
  r.ran = true;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

std::string self_executable() { return fs::read_symlink("/proc/self/exe").string(); }

std::string resource_path(const std::string& relative) {
  if (fs::exists(relative) || fs::path(relative).is_absolute()) return relative;
  const fs::path in_source = fs::path(NANOPRESS_SOURCE_DIR) / relative;
  return fs::exists(in_source) ? in_source.string() : relative;
}

}  // namespace nanopress::cli
