// The engine alone, without GStreamer: load a model, match one image, print the detections as
// the JSON records dtt-detect writes.
//   usage: dtt-engine-example MODEL IMAGE [THRESHOLD]
#include <dtt/detection_json.hpp>
#include <dtt/matcher.hpp>
#include <dtt/model.hpp>
#include <dtt/nms.hpp>
#include <dtt/pyramid.hpp>

#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <cstdlib>
#include <memory>

int main(int argc, char** argv) {
  if (argc < 3 || argc > 4) {
    std::fprintf(stderr, "usage: %s MODEL IMAGE [THRESHOLD]\n", argv[0]);
    return 2;
  }
  try {
    auto model = std::make_shared<const dtt::Model>(dtt::loadModel(argv[1]));
    const cv::Mat image = cv::imread(argv[2], cv::IMREAD_COLOR);
    if (image.empty()) {
      std::fprintf(stderr, "%s: cannot read the image\n", argv[2]);
      return 1;
    }
    dtt::MatchOptions options;
    if (argc == 4) options.threshold = std::strtof(argv[3], nullptr);
    const dtt::Matcher matcher(model);
    dtt::PyramidBuilder builder(model->params);
    const auto matches = dtt::nms(matcher.match(*builder.build(image), options), dtt::NmsOptions{}, model.get());
    for (const dtt::Match& m : matches) {
      const dtt::Pose pose = dtt::estimatePose(*model, m);
      std::printf("%s\n", dtt::toJson(dtt::makeRecord(*model, m, &pose)).dump().c_str());
    }
    std::fprintf(stderr, "%zu detections\n", matches.size());
  } catch (const std::exception& e) {  // dtt::ModelError names the file and what is wrong
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
