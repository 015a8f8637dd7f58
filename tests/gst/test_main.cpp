// main() of each GStreamer test binary: private registry, our plugin, fatal criticals.
#include "gst_test_util.hpp"

#include <gtest/gtest.h>

#ifndef DTT_TEST_BINARY
#define DTT_TEST_BINARY "gst-tests"
#endif

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  dtt::test::initGstForTests(&argc, &argv, DTT_TEST_BINARY);
  return RUN_ALL_TESTS();
}
