// Runs a reader on a FIFO in a thread. A reader that blocks (in open(), waiting for a writer) is
// reported and then released by a writer that opens and closes the FIFO, so a failing test does
// not hang.
#ifndef DRUMLAB_TESTS_ROBUSTNESS_FIFO_H_
#define DRUMLAB_TESTS_ROBUSTNESS_FIFO_H_

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <exception>
#include <filesystem>
#include <functional>
#include <future>
#include <string>
#include <thread>

namespace drumlab::testing {

inline void MakeFifo(const std::filesystem::path& path) {
  std::filesystem::remove(path);
  if (::mkfifo(path.c_str(), 0600) != 0) throw std::runtime_error("mkfifo failed: " + path.string());
}

struct FifoRead {
  bool blocked = false;
  std::string error;  // what() of the exception `read` threw, or "" when it threw none
};

inline FifoRead ReadFifo(const std::filesystem::path& fifo, const std::function<void()>& read) {
  std::promise<std::string> done;
  std::future<std::string> result = done.get_future();
  std::thread reader([&] {
    try {
      read();
      done.set_value("");
    } catch (const std::exception& e) {
      done.set_value(e.what());
    }
  });
  FifoRead out;
  out.blocked = result.wait_for(std::chrono::seconds(5)) == std::future_status::timeout;
  while (result.wait_for(std::chrono::milliseconds(100)) == std::future_status::timeout) {
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
    if (fd >= 0) ::close(fd);
  }
  reader.join();
  out.error = result.get();
  return out;
}

}  // namespace drumlab::testing

#endif  // DRUMLAB_TESTS_ROBUSTNESS_FIFO_H_
