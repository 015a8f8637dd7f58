// Parsing of the settings the tools take on the command line and the elements as properties.
#include "cli.hpp"

#include "dtt/detection_json.hpp"
#include "dtt/model.hpp"
#include "dtt/params.hpp"

#include <gtest/gtest.h>

namespace {

TEST(ParseRange, GoodText) {
  dtt::Range r;
  ASSERT_TRUE(dtt::cli::parseRange("0:360:10", r));
  EXPECT_EQ(r.min, 0);
  EXPECT_EQ(r.max, 360);
  EXPECT_EQ(r.step, 10);
  ASSERT_TRUE(dtt::cli::parseRange("1", r));
  EXPECT_EQ(r.values(), std::vector<float>{1.0f});
  ASSERT_TRUE(dtt::cli::parseRange("-180:180:7.5", r));
  EXPECT_EQ(r.values().size(), 49u);
  ASSERT_TRUE(dtt::cli::parseRange("0.8:1.2:0.1", r));
  EXPECT_EQ(r.values().size(), 5u);
}

TEST(ParseRange, BadTextLeavesTheOutputAlone) {
  dtt::Range r{5, 6, 1};
  for (const char* bad : {"a:b", "a:b:c", "1:0:1", "0:10:0", "0:10:-1", "", ":", "1:2", "1:2:3:4", "0:10:x",
                          "1x", "0:inf:1", "0:10:nan", "1:2:", "0:360:1e-7"}) {
    EXPECT_FALSE(dtt::cli::parseRange(bad, r)) << "'" << bad << "' accepted";
    EXPECT_EQ(r.min, 5) << "a failed parse changed the output";
  }
}

TEST(Spreading, ParsesWithSpacesAndRoundTrips) {
  std::vector<int> T;
  ASSERT_TRUE(dtt::Params::parseSpreading("5,8,8", T));
  EXPECT_EQ(T, (std::vector<int>{5, 8, 8}));
  ASSERT_TRUE(dtt::Params::parseSpreading(" 4 , 8 ", T));
  EXPECT_EQ(T, (std::vector<int>{4, 8}));
  dtt::Params p;
  p.T = {5, 8, 8};
  EXPECT_EQ(p.spreadingText(), "5,8,8");
  std::vector<int> back;
  ASSERT_TRUE(dtt::Params::parseSpreading(p.spreadingText(), back));
  EXPECT_EQ(back, p.T);
}

TEST(Spreading, RejectsBadText) {
  std::vector<int> T = {4, 8};
  for (const char* bad : {"", ",", "4,", ",4", "4,,8", "a", "4;8", "4.5", "-4", "4 8", "9999999"}) {
    EXPECT_FALSE(dtt::Params::parseSpreading(bad, T)) << "'" << bad << "' accepted";
    EXPECT_EQ(T, (std::vector<int>{4, 8})) << "a failed parse changed the output";
  }
}

TEST(ObjectIds, TrimsSpacesAndNamesTheUnknownObject) {
  dtt::Model m;
  m.addObject("ape");
  m.addObject("can");
  m.addObject("egg box");
  std::vector<int> ids;
  std::string err;
  ASSERT_TRUE(m.objectIds(" can ,ape,, egg box ", ids, err)) << err;
  EXPECT_EQ(ids, (std::vector<int>{1, 0, 2}));
  ASSERT_TRUE(m.objectIds("", ids, err));
  EXPECT_TRUE(ids.empty()) << "an empty list means all objects";
  ids = {7};
  EXPECT_FALSE(m.objectIds("ape, duck", ids, err));
  EXPECT_NE(err.find("\"duck\""), std::string::npos) << err;
  EXPECT_EQ(ids, std::vector<int>{7}) << "a failed lookup changed the output";
}

TEST(DetectionRecord, OneWriterOneReaderRoundTrip) {
  dtt::Model model;
  model.addObject("ape");
  dtt::Template t;
  t.object_id = 0;
  t.rotation = 32.46f;
  t.scale = 1.23456f;
  t.view_id = 9;
  model.addTemplate(t);
  dtt::Match m;
  m.template_id = 0;
  m.object_id = 0;
  m.score = 87.26f;
  m.box = cv::Rect(-3, 4, 50, 60);
  dtt::Pose p;
  p.valid = true;
  p.t = cv::Vec3d(1, 2, 600);
  const nlohmann::json j = dtt::detectionToJson(model, m, &p);
  EXPECT_EQ(j.dump(), R"({"box":[-3,4,50,60],"object":"ape","pose":{"R":[1.0,0.0,0.0,0.0,1.0,0.0,0.0,0.0,1.0],)"
                      R"("t":[1.0,2.0,600.0]},"rotation":32.5,"scale":1.235,"score":87.3,"template_id":0,"view_id":9})");
  const dtt::DetectionRecord r = dtt::recordFromJson(j);
  EXPECT_EQ(r.object, "ape");
  EXPECT_EQ(r.box, cv::Rect2d(-3, 4, 50, 60));
  EXPECT_EQ(r.view_id, 9);
  EXPECT_TRUE(r.pose.valid);
  EXPECT_EQ(dtt::toJson(r), j) << "writing what was read gives the same line";
  // Unknown ids: object "?" and the template fields' defaults; no pose when invalid.
  m.object_id = 5;
  m.template_id = 7;
  const nlohmann::json u = dtt::detectionToJson(model, m);
  EXPECT_EQ(u["object"], "?");
  EXPECT_EQ(u["rotation"], 0.0);
  EXPECT_FALSE(u.contains("pose"));
}

TEST(DetectionRecord, ReaderNamesTheBadField) {
  auto errorOf = [](const char* text) {
    try {
      dtt::recordFromJson(nlohmann::json::parse(text));
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(errorOf(R"({"score": 1, "box": [0, 0, 1, 1]})").find("\"object\""), std::string::npos);
  EXPECT_NE(errorOf(R"({"object": "a", "box": [0, 0, 1, 1]})").find("\"score\""), std::string::npos);
  EXPECT_NE(errorOf(R"({"object": "a", "score": 1, "box": [0, 0, 1]})").find("\"box\""), std::string::npos);
  EXPECT_NE(errorOf(R"({"object": "a", "score": 1, "box": [0, 0, 1, 1], "view_id": "x"})").find("\"view_id\""),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"object": "a", "score": 1, "box": [0, 0, 1, 1], "pose": {"R": [1], "t": [0, 0, 1]}})")
                .find("\"pose\""),
            std::string::npos);
  EXPECT_EQ(errorOf(R"({"object": "a", "score": 1, "box": [0.5, 0, 1, 1]})"), "accepted")
      << "other detectors' records need only object, score and box";
}

TEST(Args, ValuesFlagsAndErrors) {
  const char* argv[] = {"tool", "--model", "m.dtt", "--threshold=85", "--help", "a.png", "b.png"};
  dtt::cli::Args a(7, const_cast<char**>(argv), {"model", "threshold"}, {"help"});
  ASSERT_TRUE(a.ok()) << a.error();
  EXPECT_EQ(a.get("model"), "m.dtt");
  EXPECT_DOUBLE_EQ(a.number("threshold", 80, 0, 100), 85);
  EXPECT_TRUE(a.has("help"));
  EXPECT_EQ(a.positional(), (std::vector<std::string>{"a.png", "b.png"}));
  EXPECT_DOUBLE_EQ(a.number("threshold", 80, 0, 50), 80);
  EXPECT_NE(a.error().find("0..50"), std::string::npos) << a.error();
  const char* bad[] = {"tool", "--colour", "1"};
  dtt::cli::Args b(3, const_cast<char**>(bad), {"model"}, {});
  EXPECT_FALSE(b.ok());
  EXPECT_NE(b.error().find("--colour"), std::string::npos) << b.error();
  const char* missing[] = {"tool", "--model"};
  dtt::cli::Args c(2, const_cast<char**>(missing), {"model"}, {});
  EXPECT_NE(c.error().find("needs a value"), std::string::npos) << c.error();
}

}  // namespace
