// Byte-level access to model files for the tests that damage them: read and write whole files,
// find a chunk, and fix the checksum after a patch so that the loader reaches the chunk.
#pragma once

#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace dtt::test {

// Header layout the loader documents: magic[8], version u32, header size u32, payload size u64,
// crc32 u32, reserved u32; then the payload of chunks (tag[4], version u32, size u64, body).
constexpr size_t kHeader = 32, kVersionAt = 8, kPayloadSizeAt = 16, kCrcAt = 24;

inline std::vector<char> readFile(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline void writeFile(const std::string& p, const std::vector<char>& data) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(data.data(), static_cast<std::streamsize>(data.size()));
}

inline void fixCrc(std::vector<char>& d) {
  const uint32_t crc = static_cast<uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(d.data() + kHeader), static_cast<uInt>(d.size() - kHeader)));
  std::memcpy(d.data() + kCrcAt, &crc, 4);
}

// Appends a chunk (version 1) to the payload, fixing the header's payload size and checksum.
inline void appendChunk(std::vector<char>& d, const char* tag, const std::vector<char>& body) {
  const uint32_t version = 1;
  const uint64_t size = body.size();
  d.insert(d.end(), tag, tag + 4);
  d.insert(d.end(), reinterpret_cast<const char*>(&version), reinterpret_cast<const char*>(&version) + 4);
  d.insert(d.end(), reinterpret_cast<const char*>(&size), reinterpret_cast<const char*>(&size) + 8);
  d.insert(d.end(), body.begin(), body.end());
  const uint64_t payload = d.size() - kHeader;
  std::memcpy(d.data() + kPayloadSizeAt, &payload, 8);
  fixCrc(d);
}

// Little-endian bytes of plain values, for hand-made chunk bodies.
template <typename... T>
std::vector<char> bytesOf(T... v) {
  std::vector<char> out;
  (out.insert(out.end(), reinterpret_cast<const char*>(&v), reinterpret_cast<const char*>(&v) + sizeof(v)), ...);
  return out;
}

// Offset of a chunk's header in a model file (0 = none).
inline size_t chunkAt(const std::vector<char>& d, const char* tag) {
  for (size_t at = kHeader; at + 16 <= d.size();) {
    uint64_t size = 0;
    std::memcpy(&size, d.data() + at + 8, 8);
    if (std::string(d.data() + at, 4) == tag) return at;
    at += 16 + size;
  }
  return 0;
}

}  // namespace dtt::test
