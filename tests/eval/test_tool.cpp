// The built dtt-eval binary: exit codes and the one JSON line on stdout.
#include "eval_test_util.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdio>
#include <sys/wait.h>

using dtt::eval::test::TempDir;

namespace {

struct ToolRun {
  int status = -1;
  std::string out;
};

ToolRun run(const std::string& args) {
  ToolRun r;
  const std::string cmd = std::string("'") + DTT_EVAL_EXE + "' " + args + " 2>/dev/null";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = ::pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

}  // namespace

TEST(EvalTool, HelpExitsZero) {
  const ToolRun r = run("--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("--detections"), std::string::npos);
}

TEST(EvalTool, BadUsageExitsTwo) {
  EXPECT_EQ(run("").status, 2);
  EXPECT_EQ(run("--gt x.json").status, 2);
  EXPECT_EQ(run("--gt x.json --detections d.jsonl --iou abc").status, 2);
  EXPECT_EQ(run("--gt x.json --detections d.jsonl --bbox full").status, 2);
  EXPECT_EQ(run("--frobnicate").status, 2);
}

TEST(EvalTool, SmallCasePrintsOneJsonLine) {
  TempDir dir;
  const std::string gt = dir.write("gt.json", R"({"images": [{"image": "a.png", "objects": [
      {"object": "part", "box": [10, 10, 100, 100]}, {"object": "part", "box": [300, 10, 100, 100]}]}]})");
  const std::string dets = dir.write("d.jsonl",
      R"({"image": "a.png", "detections": [{"object": "part", "score": 90, "box": [10, 10, 100, 100]}]})" "\n");
  const ToolRun r = run("--gt '" + gt + "' --detections '" + dets + "' --out '" + dir.path() + "/out'");
  ASSERT_EQ(r.status, 0);
  ASSERT_FALSE(r.out.empty());
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1);  // exactly one line
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_DOUBLE_EQ(j["objects"]["part"]["ap50"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j["objects"]["part"]["p_at_r50"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(j["objects"]["part"]["p_at_r70"].get<double>(), 0.0);
  EXPECT_EQ(j["objects"]["part"]["gt"].get<int>(), 2);
  EXPECT_DOUBLE_EQ(j["mean"]["ap50"].get<double>(), 0.5);
  EXPECT_TRUE(std::filesystem::exists(dir.path() + "/out/pr_all.png"));
}

TEST(EvalTool, MalformedInputExitsOne) {
  TempDir dir;
  const std::string gt = dir.write("gt.json", R"({"images": []})");
  const std::string dets = dir.write("d.jsonl", "{\"image\": \"a.png\", \"detections\": []}\n{oops\n");
  EXPECT_EQ(run("--gt '" + gt + "' --detections '" + dets + "'").status, 1);
  EXPECT_EQ(run("--gt '" + dir.path() + "/none.json' --detections '" + dets + "'").status, 1);
}
