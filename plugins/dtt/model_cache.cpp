#include "model_cache.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <map>
#include <mutex>

namespace {

struct Entry {
  struct timespec mtime {};
  off_t size = 0;
  ino_t inode = 0;
  std::weak_ptr<const dtt::Model> model;
};

std::mutex cache_mutex;
std::map<std::string, Entry> cache;

}  // namespace

std::shared_ptr<const dtt::Model> dttLoadModelShared(const std::string& path) {
  if (path.empty()) throw dtt::ModelError("no model file given");
  struct stat st {};
  if (stat(path.c_str(), &st) != 0)
    throw dtt::ModelError(path + ": " + std::strerror(errno));
  {
    std::lock_guard<std::mutex> lock(cache_mutex);
    auto it = cache.find(path);
    if (it != cache.end() && it->second.size == st.st_size && it->second.inode == st.st_ino &&
        it->second.mtime.tv_sec == st.st_mtim.tv_sec && it->second.mtime.tv_nsec == st.st_mtim.tv_nsec)
      if (auto m = it->second.model.lock()) return m;
  }
  // Loading can take a while: do it outside the lock.
  auto model = std::make_shared<const dtt::Model>(dtt::loadModel(path));
  std::lock_guard<std::mutex> lock(cache_mutex);
  Entry& e = cache[path];
  e.mtime = st.st_mtim;
  e.size = st.st_size;
  e.inode = st.st_ino;
  e.model = model;
  return model;
}

std::shared_ptr<dtt::Ranker> dttLoadRanker(GstElement* element, const std::string& path) {
  if (path.empty()) {
    GST_ELEMENT_ERROR(element, RESOURCE, NOT_FOUND, ("No ranking network given."),
                      ("set the \"network\" property to a ranker descriptor (.json, from dtt-rank-train)"));
    return nullptr;
  }
  try {
    return std::make_shared<dtt::Ranker>(path);
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(element, RESOURCE, OPEN_READ, ("Could not load ranking network \"%s\".", path.c_str()),
                      ("%s", e.what()));
    return nullptr;
  }
}
