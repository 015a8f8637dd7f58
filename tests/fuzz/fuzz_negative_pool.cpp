// The negative pool reader (the DTT training cache file). The input is the file without its
// trailing CRC-32; the target appends the right one, so mutations reach the level, image and
// window parsing instead of failing the checksum. NegativeError is its only refusal.
#include "dtt/learn/negatives.hpp"
#include "fuzz_util.hpp"

#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = (dtt_fuzz::scratchDir("negatives") / "negatives.pool").string();
  std::vector<uint8_t> file(data, data + size);
  const uint32_t crc = static_cast<uint32_t>(crc32(0L, data, static_cast<uInt>(size)));
  file.resize(size + 4);
  std::memcpy(file.data() + size, &crc, 4);
  dtt_fuzz::writeFile(path, file.data(), file.size());
  try {
    (void)dtt::learn::loadNegativePool(path);
  } catch (const dtt::learn::NegativeError& e) {
    dtt_fuzz::refused(e);
  }
  return 0;
}
