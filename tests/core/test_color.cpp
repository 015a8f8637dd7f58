// Colour check: classes, the spread colour map, template samples and the check on matches.
#include "dtt/color.hpp"
#include "dtt/matcher.hpp"
#include "dtt/nms.hpp"
#include "dtt/pyramid.hpp"
#include "dtt/train.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace {

int sectorOf(uint8_t c) {
  for (int i = 0; i < dtt::kHueSectors; ++i)
    if (c == (1u << i)) return i;
  return -1;
}

TEST(Color, ClassesFollowHueAndSeparateGrey) {
  EXPECT_EQ(sectorOf(dtt::colorClass({0, 0, 255})), 0);    // red
  EXPECT_EQ(sectorOf(dtt::colorClass({0, 255, 0})), 2);    // green, 120 deg
  EXPECT_EQ(sectorOf(dtt::colorClass({255, 0, 0})), 4);    // blue, 240 deg
  EXPECT_EQ(sectorOf(dtt::colorClass({0, 255, 255})), 1);  // yellow, 60 deg
  EXPECT_EQ(dtt::colorClass({128, 128, 128}), dtt::kAchromatic);
  EXPECT_EQ(dtt::colorClass({200, 210, 205}), dtt::kAchromatic);  // nearly white
  EXPECT_EQ(dtt::colorClass({0, 10, 20}), dtt::kAchromatic);      // too dark for a hue
}

// The map's classes, pixel by pixel, follow the rule written out: OpenCV's full-range HSV, the
// hue's sector (7 of 256 / 7 each), achromatic below saturation 64 or value 40. Random colours
// hit every sector boundary and both grey limits.
TEST(Color, MapClassesFollowTheRuleAtEveryPixel) {
  cv::Mat img(97, 131, CV_8UC3);  // odd sizes: no row is a whole number of vector lanes
  cv::RNG(5).fill(img, cv::RNG::UNIFORM, 0, 256);
  cv::Mat hsv;
  cv::cvtColor(img, hsv, cv::COLOR_BGR2HSV_FULL);
  const cv::Mat map = dtt::colorMap(img, 1);  // a 1 x 1 window: the classes themselves
  ASSERT_EQ(map.size(), img.size());
  int grey = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = hsv.at<cv::Vec3b>(y, x);
      const bool achromatic = p[1] < 64 || p[2] < 40;
      grey += achromatic;
      const uint8_t want = achromatic ? dtt::kAchromatic : static_cast<uint8_t>(1u << (p[0] * dtt::kHueSectors >> 8));
      ASSERT_EQ(map.at<uint8_t>(y, x), want) << x << "," << y;
      ASSERT_EQ(dtt::colorClass(img.at<cv::Vec3b>(y, x)), want);
    }
  EXPECT_GT(grey, 100);
  EXPECT_LT(grey, img.rows * img.cols / 2);
}

TEST(Color, AcceptedClassesWrapRoundTheHueCircle) {
  const uint8_t red = 1u << 0, last = 1u << (dtt::kHueSectors - 1);
  EXPECT_EQ(dtt::acceptedClasses(red), red | (1u << 1) | last);
  EXPECT_EQ(dtt::acceptedClasses(last), last | (1u << (dtt::kHueSectors - 2)) | red);
  EXPECT_EQ(dtt::acceptedClasses(dtt::kAchromatic), dtt::kAchromatic);
}

TEST(Color, MapSpreadsClassesOverTheWindow) {
  cv::Mat img(20, 20, CV_8UC3, cv::Scalar(0, 0, 255));
  img.at<cv::Vec3b>(10, 10) = cv::Vec3b(255, 0, 0);
  const cv::Mat map = dtt::colorMap(img, 5);
  const uint8_t blue = dtt::colorClass({255, 0, 0}), red = dtt::colorClass({0, 0, 255});
  EXPECT_EQ(map.at<uint8_t>(10, 12), blue | red);
  EXPECT_EQ(map.at<uint8_t>(10, 13), red);
  EXPECT_EQ(map.at<uint8_t>(0, 0), red);
  EXPECT_THROW(dtt::colorMap(cv::Mat(4, 4, CV_8U)), std::invalid_argument);
  EXPECT_THROW(dtt::colorMap(cv::Mat()), std::invalid_argument);
}

// A two-colour disc learnt by makeTemplate: its samples agree with the image it came from, not
// with the same shape in other colours.
class ColorTemplate : public ::testing::Test {
 protected:
  static cv::Mat disc(const cv::Scalar& top, const cv::Scalar& bottom) {
    cv::Mat img(200, 200, CV_8UC3, cv::Scalar(40, 40, 40));
    cv::ellipse(img, {100, 100}, {60, 60}, 0, 180, 360, top, cv::FILLED);
    cv::ellipse(img, {100, 100}, {60, 60}, 0, 0, 180, bottom, cv::FILLED);
    return img;
  }
  void SetUp() override {
    cv::Mat mask(200, 200, CV_8U, cv::Scalar(0));
    cv::circle(mask, {100, 100}, 60, 255, cv::FILLED);
    image_ = disc({0, 200, 255}, {255, 80, 0});  // orange above blue
    auto t = dtt::makeTemplate(image_, mask, dtt::Params(), dtt::FeatureParams());
    ASSERT_TRUE(t.has_value());
    tpl_ = *t;
    // Where the template's origin lies in the training image: its box sits on the disc's box.
    origin_ = cv::Point(40 - tpl_.box.x, 40 - tpl_.box.y);
  }
  cv::Mat image_;
  dtt::Template tpl_;
  cv::Point origin_;
};

TEST_F(ColorTemplate, SamplesAreInsideAndAgreeWithTheirImage) {
  ASSERT_GE(tpl_.colors.size(), 16u);
  EXPECT_LE(tpl_.colors.size(), 32u);
  for (const auto& s : tpl_.colors) {
    const cv::Point p(origin_.x + s.x, origin_.y + s.y);
    EXPECT_LT(cv::norm(p - cv::Point(100, 100)), 60) << "sample outside the disc at " << p;
  }
  const cv::Mat map = dtt::colorMap(image_);
  EXPECT_FLOAT_EQ(dtt::colorAgreement(tpl_, map, origin_.x, origin_.y), 1.0f);
  // The spread map tolerates a small offset.
  EXPECT_FLOAT_EQ(dtt::colorAgreement(tpl_, map, origin_.x + 2, origin_.y - 2), 1.0f);
}

TEST_F(ColorTemplate, OtherColoursDisagreeAndFailTheCheck) {
  const cv::Mat swapped = dtt::colorMap(disc({255, 80, 0}, {0, 200, 255}));  // blue above orange
  const cv::Mat grey = dtt::colorMap(disc({150, 150, 150}, {90, 90, 90}));
  EXPECT_LT(dtt::colorAgreement(tpl_, swapped, origin_.x, origin_.y), 0.1f);
  EXPECT_LT(dtt::colorAgreement(tpl_, grey, origin_.x, origin_.y), 0.1f);

  dtt::Model model;
  model.addObject("disc");
  tpl_.object_id = 0;
  model.addTemplate(tpl_);
  dtt::Template plain = tpl_;
  plain.colors.clear();  // no samples: nothing to check, always kept
  model.addTemplate(plain);
  auto matchOf = [&](int id) {
    dtt::Match m;
    m.x = origin_.x;
    m.y = origin_.y;
    m.template_id = id;
    m.object_id = 0;
    return m;
  };
  std::vector<dtt::Match> ms = {matchOf(0), matchOf(1)};
  dtt::colorCheck(ms, model, swapped, 0.5f);
  ASSERT_EQ(ms.size(), 1u);
  EXPECT_EQ(ms[0].template_id, 1);
  ms = {matchOf(0), matchOf(1)};
  dtt::colorCheck(ms, model, dtt::colorMap(image_), 0.5f);
  EXPECT_EQ(ms.size(), 2u);
  // Off the image, samples count as disagreeing.
  EXPECT_LT(dtt::colorAgreement(tpl_, dtt::colorMap(image_), -150, -150), 0.01f);
}

TEST(Color, GreyTrainingImagesGiveNoSamples) {
  cv::Mat img(120, 120, CV_8U, cv::Scalar(30)), mask(120, 120, CV_8U, cv::Scalar(0));
  cv::rectangle(img, {30, 30, 60, 60}, 220, cv::FILLED);
  cv::rectangle(mask, {30, 30, 60, 60}, 255, cv::FILLED);
  auto t = dtt::makeTemplate(img, mask, dtt::Params(), dtt::FeatureParams());
  ASSERT_TRUE(t.has_value());
  EXPECT_TRUE(t->colors.empty());
}

}  // namespace

namespace {

// In the matcher: two discs of the same shape, one in the learnt colours; with the check on,
// only that one is found.
TEST_F(ColorTemplate, MatcherKeepsOnlyTheRightColours) {
  auto model = std::make_shared<dtt::Model>();
  model->addObject("disc");
  tpl_.object_id = 0;
  model->addTemplate(tpl_);
  cv::Mat scene(240, 480, CV_8UC3, cv::Scalar(40, 40, 40));
  image_(cv::Rect(30, 30, 140, 140)).copyTo(scene(cv::Rect(30, 50, 140, 140)));          // learnt colours
  disc({255, 80, 0}, {0, 200, 255})(cv::Rect(30, 30, 140, 140)).copyTo(scene(cv::Rect(290, 50, 140, 140)));
  const dtt::Matcher matcher(model);
  dtt::PyramidBuilder builder(model->params);
  builder.setColorMaps(true);
  auto pyr = builder.build(scene);
  ASSERT_EQ(pyr->color_map.size(), scene.size());
  dtt::MatchOptions opt;
  auto found = dtt::nms(matcher.match(*pyr, opt), {0.3f, dtt::NmsMode::AcrossObjects});
  ASSERT_EQ(found.size(), 2u) << "the shape alone matches both discs";
  opt.color_check = 0.6f;
  found = dtt::nms(matcher.match(*pyr, opt), {0.3f, dtt::NmsMode::AcrossObjects});
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LT(found[0].box.x, 240) << "kept the disc in the wrong colours";
  // A pyramid without a colour map cannot be checked: a clear error, not a silent pass.
  dtt::PyramidBuilder plain(model->params);
  EXPECT_THROW(matcher.match(*plain.build(scene), opt), std::invalid_argument);
  opt.color_check = 1.5f;
  EXPECT_THROW(matcher.match(*pyr, opt), std::invalid_argument);
  // detect() builds the colour map itself when the check is on.
  opt.color_check = 0.6f;
  EXPECT_EQ(dtt::nms(matcher.detect(scene, opt), {0.3f, dtt::NmsMode::AcrossObjects}).size(), 1u);
  // Grey frames get no map even when asked for.
  cv::Mat grey;
  cv::cvtColor(scene, grey, cv::COLOR_BGR2GRAY);
  EXPECT_TRUE(builder.build(grey)->color_map.empty());
}

}  // namespace
