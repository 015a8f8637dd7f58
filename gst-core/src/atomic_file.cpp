#include "dtt/atomic_file.hpp"

#include <cerrno>
#include <csignal>
#include <cstring>
#include <dirent.h>
#include <fcntl.h>
#include <random>
#include <sys/file.h>
#include <unistd.h>

namespace dtt {
namespace {

std::string folderOf(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
}

// The writer's pid in "<base>.tmp.<pid>.<n>", or -1 when `name` is not such a name.
long writerOf(const std::string& name, const std::string& base) {
  const std::string prefix = base + ".tmp.";
  if (name.compare(0, prefix.size(), prefix) != 0) return -1;
  const std::string rest = name.substr(prefix.size());
  const size_t dot = rest.find('.');
  if (dot == 0 || dot == std::string::npos || dot + 1 == rest.size()) return -1;
  if (rest.find_first_not_of("0123456789") != dot || rest.find_first_not_of("0123456789", dot + 1) != std::string::npos)
    return -1;
  if (dot > 9) return -1;
  return std::stol(rest.substr(0, dot));
}

}  // namespace

int removeStaleTemporaries(const std::string& path) {
  const std::string dir = folderOf(path);
  const size_t slash = path.find_last_of('/');
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  DIR* d = ::opendir(dir.c_str());
  if (!d) return 0;
  int removed = 0;
  while (const dirent* e = ::readdir(d)) {
    const std::string name = e->d_name;
    const long pid = writerOf(name, base);
    // Only a writer that is gone: kill(pid, 0) fails with ESRCH. EPERM means it lives (another user).
    if (pid <= 0 || pid == getpid() || ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
    const std::string full = dir + "/" + name;
    const int fd = ::open(full.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0) continue;
    // Writers hold an exclusive lock on their temporary file; a free lock confirms no one writes
    // it (the pid may belong to another pid namespace sharing the folder).
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0 && ::unlink(full.c_str()) == 0) ++removed;
    ::close(fd);
  }
  ::closedir(d);
  return removed;
}

void writeFileAtomically(const std::string& path, const std::vector<const std::vector<char>*>& parts) {
  auto errnoText = [] { return std::string(std::strerror(errno)); };
  std::mt19937_64 rng(std::random_device{}());
  const std::string tmp = path + ".tmp." + std::to_string(getpid()) + "." + std::to_string(rng() % 1000000);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(path + ": cannot create " + tmp + ": " + errnoText());
  ::flock(fd, LOCK_EX | LOCK_NB);  // marks the file as being written (see removeStaleTemporaries)
  removeStaleTemporaries(path);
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
  const int dfd = ::open(folderOf(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace dtt
