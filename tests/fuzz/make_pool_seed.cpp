// Writes a small real negative pool for the fuzz-negative-pool seeds: the default pool holds
// 10,000 windows (over 100 KB), far more than the reader needs to be exercised.
//   fuzz-make-pool-seed OUT.pool WINDOWS MAX_SIDE IMAGE...
// The committed seed is the file without its last 4 bytes (the target appends the CRC-32).
#include "dtt/learn/negatives.hpp"

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: %s OUT.pool WINDOWS MAX_SIDE IMAGE...\n", argv[0]);
    return 2;
  }
  try {
    dtt::learn::NegativeOptions o;
    o.windows = std::atoi(argv[2]);
    o.max_side = std::atoi(argv[3]);
    const std::vector<std::string> images(argv + 4, argv + argc);
    const dtt::learn::NegativePool pool = dtt::learn::buildNegativePool(images, dtt::Params(), o);
    dtt::learn::saveNegativePool(pool, argv[1]);
    dtt::learn::loadNegativePool(argv[1]);  // the seed must be a pool the reader accepts
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
