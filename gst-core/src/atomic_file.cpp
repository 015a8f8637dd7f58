#include "dtt/atomic_file.hpp"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <random>
#include <unistd.h>

namespace dtt {

void writeFileAtomically(const std::string& path, const std::vector<const std::vector<char>*>& parts) {
  auto errnoText = [] { return std::string(std::strerror(errno)); };
  std::mt19937_64 rng(std::random_device{}());
  const std::string tmp = path + ".tmp." + std::to_string(getpid()) + "." + std::to_string(rng() % 1000000);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(path + ": cannot create " + tmp + ": " + errnoText());
  auto writeAll = [&](const std::vector<char>& b) {
    size_t off = 0;
    while (off < b.size()) {
      const ssize_t k = ::write(fd, b.data() + off, b.size() - off);
      if (k < 0 && errno == EINTR) continue;
      if (k <= 0) return false;
      off += static_cast<size_t>(k);
    }
    return true;
  };
  bool ok = true;
  for (const std::vector<char>* p : parts) ok = ok && writeAll(*p);
  ok = ok && ::fsync(fd) == 0;
  const std::string err = ok ? "" : errnoText();
  if (::close(fd) != 0 || !ok) {
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": write failed: " + (err.empty() ? errnoText() : err));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string e = errnoText();
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": cannot rename the temporary file into place: " + e);
  }
  // Make the rename durable too.
  const size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace dtt
