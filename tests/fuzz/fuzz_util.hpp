// Helpers shared by the fuzz targets: the readers under test take paths, so each process writes
// its inputs into its own scratch folder (parallel fuzzers and replays must not share files).
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <exception>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace dtt_fuzz {

// $TMPDIR/dtt-fuzz-<tag>-<pid>, created on first use and removed when the process exits normally.
inline const std::filesystem::path& scratchDir(const char* tag) {
  static const std::filesystem::path dir = [tag] {
    const char* tmp = std::getenv("TMPDIR");
    std::filesystem::path d = std::filesystem::path(tmp && *tmp ? tmp : "/tmp") /
                              ("dtt-fuzz-" + std::string(tag) + "-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  static const bool registered = [] {
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(dir, ec);
    });
    return true;
  }();
  (void)registered;
  return dir;
}

inline void writeFile(const std::filesystem::path& path, const uint8_t* data, size_t size) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!f) std::abort();  // a full /tmp would make every input look harmless
}

inline void writeFile(const std::filesystem::path& path, const std::string& text) {
  writeFile(path, reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

// With DTT_FUZZ_VERBOSE set, prints why the reader refused an input (to check that seeds are
// accepted, or how far they get); silent otherwise, as printing slows fuzzing down.
inline void refused(const std::exception& e) {
  static const bool verbose = std::getenv("DTT_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "refused: %s\n", e.what());
}

}  // namespace dtt_fuzz
