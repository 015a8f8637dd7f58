// main() of each GStreamer test binary: private registry, our plugin, fatal criticals.
#include "gst_test_util.hpp"

#include <gtest/gtest.h>

#include <cstdlib>

#ifndef DTT_TEST_BINARY
#define DTT_TEST_BINARY "gst-tests"
#endif

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  dtt::test::initGstForTests(&argc, &argv, DTT_TEST_BINARY);
  // A child process of a test (tests that kill a pipeline): runs that pipeline, built the same
  // way as this binary (sanitizers included), instead of the tests.
  if (const char* child = std::getenv("DTT_TEST_CHILD_PIPELINE")) return dtt::test::runChildPipeline(child);
  return RUN_ALL_TESTS();
}
