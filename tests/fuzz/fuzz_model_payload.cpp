// The model reader's chunk parsers: the input is the payload (the bytes after the 32-byte
// header), and a valid header with the right size and CRC-32 is put in front of it, so that
// mutations reach PARM, OBJS, TMPL, ... instead of failing the checksum.
#include "fuzz_util.hpp"
#include "model_check.hpp"

#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <vector>

namespace {

template <typename T>
void put(std::vector<char>& b, T v) {
  const size_t n = b.size();
  b.resize(n + sizeof(T));
  std::memcpy(&b[n], &v, sizeof(T));  // little-endian, as the file format
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<char> file(std::begin("DTTMODEL"), std::begin("DTTMODEL") + 8);
  put<uint32_t>(file, dtt::kModelVersion);
  put<uint32_t>(file, 32);
  put<uint64_t>(file, size);
  put<uint32_t>(file, static_cast<uint32_t>(crc32(0L, data, static_cast<uInt>(size))));
  put<uint32_t>(file, 0);
  file.insert(file.end(), data, data + size);
  try {
    const dtt::Model m = dtt::parseModel(file.data(), file.size(), "fuzz");
    dtt_fuzz::checkRoundTrip(m);
  } catch (const dtt::ModelError& e) {
    dtt_fuzz::refused(e);
  }
  return 0;
}
