#include "dtt/rank.hpp"

#include "area_resize.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>
#include <stdexcept>

namespace dtt {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

[[noreturn]] void fail(const std::string& path, const std::string& what) { throw RankerError(path + ": " + what); }

double number(const json& j, const char* key, const std::string& path, double lo, double hi) {
  if (!j.contains(key) || !j[key].is_number()) fail(path, std::string("\"") + key + "\" must be a number");
  const double v = j[key].get<double>();
  if (!(v >= lo && v <= hi))
    fail(path, std::string("\"") + key + "\" is " + std::to_string(v) + ", outside " + std::to_string(lo) + ".." +
                   std::to_string(hi));
  return v;
}

cv::Scalar triple(const json& j, const char* key, const std::string& path, bool positive) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3)
    fail(path, std::string("\"") + key + "\" must be an array of 3 numbers");
  cv::Scalar s;
  for (int i = 0; i < 3; ++i) {
    if (!j[key][i].is_number()) fail(path, std::string("\"") + key + "\" must be an array of 3 numbers");
    s[i] = j[key][i].get<double>();
    if (!std::isfinite(s[i]) || (positive && !(s[i] > 0)))
      fail(path, std::string("\"") + key + "\" holds a bad value");
  }
  return s;
}

}  // namespace

RankerDescription RankerDescription::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open the ranker descriptor");
  std::stringstream text;
  text << in.rdbuf();
  return parse(text.str(), path);
}

RankerDescription RankerDescription::parse(const std::string& text, const std::string& path) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    fail(path, std::string("not a JSON ranker descriptor (") + e.what() + ")");
  }
  // json::value() throws when the key holds another type: look before taking it.
  if (!j.is_object() || !j.contains("format") || !j["format"].is_string() ||
      j["format"].get<std::string>() != "dtt-ranker")
    fail(path, "not a ranker descriptor (\"format\" must be \"dtt-ranker\"; give the .json next to the .onnx)");
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"].get<int>() != 1)
    fail(path, "unsupported ranker descriptor version (this build reads version 1)");
  RankerDescription d;
  d.path = path;
  if (!j.contains("network") || !j["network"].is_string() || j["network"].get<std::string>().empty())
    fail(path, "\"network\" must name the ONNX file");
  fs::path net = j["network"].get<std::string>();
  if (net.is_relative()) net = fs::path(path).parent_path() / net;
  d.network = net.string();
  if (!j.contains("input") || !j["input"].is_object()) fail(path, "\"input\" must be an object");
  const json& in_j = j["input"];
  d.input_size = static_cast<int>(number(in_j, "size", path, 8, 1024));
  if (in_j.contains("channels") && !in_j["channels"].is_string())
    fail(path, "\"input.channels\" must be \"rgb\" or \"bgr\"");
  const std::string ch = in_j.contains("channels") ? in_j["channels"].get<std::string>() : "rgb";
  if (ch != "rgb" && ch != "bgr") fail(path, "\"input.channels\" must be \"rgb\" or \"bgr\"");
  d.rgb = ch == "rgb";
  d.mean = triple(in_j, "mean", path, false);
  d.stddev = triple(in_j, "std", path, true);
  d.context = number(in_j, "context", path, 1, 10);
  d.scale = number(j, "scale", path, 1e-3, 1e4);
  d.embedding = static_cast<int>(number(j, "embedding", path, 1, 1 << 16));
  if (!j.contains("objects") || !j["objects"].is_array() || j["objects"].empty())
    fail(path, "\"objects\" must be a non-empty array");
  d.prototypes.create(static_cast<int>(j["objects"].size()), d.embedding, CV_32F);
  for (size_t i = 0; i < j["objects"].size(); ++i) {
    const json& o = j["objects"][i];
    if (!o.is_object() || !o.contains("name") || !o["name"].is_string() || o["name"].get<std::string>().empty())
      fail(path, "object " + std::to_string(i) + " has no name");
    const std::string name = o["name"].get<std::string>();
    if (std::find(d.objects.begin(), d.objects.end(), name) != d.objects.end())
      fail(path, "object \"" + name + "\" is listed twice");
    if (!o.contains("prototype") || !o["prototype"].is_array() ||
        o["prototype"].size() != static_cast<size_t>(d.embedding))
      fail(path, "object \"" + name + "\": \"prototype\" must hold " + std::to_string(d.embedding) + " numbers");
    float* row = d.prototypes.ptr<float>(static_cast<int>(i));
    for (int k = 0; k < d.embedding; ++k) {
      const json& v = o["prototype"][k];
      // A double beyond float's range would overflow the conversion (undefined behaviour).
      if (!v.is_number() || !(std::abs(v.get<double>()) <= std::numeric_limits<float>::max()))
        fail(path, "object \"" + name + "\": the prototype holds a non-number or a number out of range");
      row[k] = static_cast<float>(v.get<double>());
    }
    const double n = cv::norm(d.prototypes.row(static_cast<int>(i)));
    if (!(n > 1e-12) || !std::isfinite(n)) fail(path, "object \"" + name + "\": the prototype is zero or not finite");
    d.prototypes.row(static_cast<int>(i)) *= 1.0 / n;
    d.objects.push_back(name);
  }
  return d;
}

cv::Mat rankingCrop(const cv::Mat& image, const cv::Rect2d& box, double context, int size) {
  if (image.empty()) throw std::invalid_argument("rankingCrop: empty image");
  if (!(box.width > 0 && box.height > 0) || !(context > 0) || size < 1)
    throw std::invalid_argument("rankingCrop: the box needs a positive size");
  cv::Mat bgr;
  if (image.channels() == 1)
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  else if (image.channels() == 4)
    cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
  else
    bgr = image;
  const double cx = box.x + box.width / 2, cy = box.y + box.height / 2;
  const int side = std::max(1, static_cast<int>(std::floor(std::max(box.width, box.height) * context + 0.5)));
  const int x0 = static_cast<int>(std::floor(cx - side / 2.0 + 0.5));
  const int y0 = static_cast<int>(std::floor(cy - side / 2.0 + 0.5));
  const cv::Rect want(x0, y0, side, side);
  const cv::Rect inside = want & cv::Rect(0, 0, bgr.cols, bgr.rows);
  cv::Mat square;
  if (inside == want) {
    square = bgr(want);
  } else if (!inside.empty()) {
    cv::copyMakeBorder(bgr(inside), square, inside.y - want.y, want.br().y - inside.br().y, inside.x - want.x,
                       want.br().x - inside.br().x, cv::BORDER_REPLICATE);
  } else {
    // Missing the image entirely: each pixel takes the nearest edge pixel, as the replicated
    // border does and as the training script's crop does.
    cv::Mat mx(side, side, CV_32F), my(side, side, CV_32F);
    for (int i = 0; i < side; ++i)
      for (int j = 0; j < side; ++j) {
        mx.at<float>(i, j) = static_cast<float>(std::clamp(x0 + j, 0, bgr.cols - 1));
        my.at<float>(i, j) = static_cast<float>(std::clamp(y0 + i, 0, bgr.rows - 1));
      }
    cv::remap(bgr, square, mx, my, cv::INTER_NEAREST, cv::BORDER_REPLICATE);
  }
  cv::Mat out;
  resizeArea8UC3(square, cv::Size(size, size), out);  // cv::resize(INTER_AREA), bit for bit
  return out;
}

void trimRanking(std::vector<ObjectScore>& objects, int top_k, double min_score) {
  std::stable_sort(objects.begin(), objects.end(), [](const ObjectScore& a, const ObjectScore& b) { return a.score > b.score; });
  objects.erase(std::remove_if(objects.begin(), objects.end(), [&](const ObjectScore& o) { return o.score < min_score; }),
                objects.end());
  if (top_k > 0 && objects.size() > static_cast<size_t>(top_k)) objects.resize(static_cast<size_t>(top_k));
}

namespace {

std::vector<int> allOrWanted(const Model& model, const std::vector<int>& wanted) {
  std::vector<int> order = wanted;
  if (order.empty())
    for (int i = 0; i < static_cast<int>(model.objects.size()); ++i) order.push_back(i);
  return order;
}

}  // namespace

std::vector<int> rankedObjectOrder(const std::vector<RegionRanking>& rankings, const Model& model,
                                   const std::vector<int>& wanted) {
  if (rankings.empty()) return {};
  std::vector<double> best(model.objects.size(), -1.0);
  const auto whole = std::find_if(rankings.begin(), rankings.end(), [](const RegionRanking& r) { return r.wholeFrame(); });
  if (whole != rankings.end()) {
    // The whole frame decides alone, by its order (scores may tie).
    const size_t n = whole->objects.size();
    for (size_t i = 0; i < n; ++i) {
      const int id = model.findObject(whole->objects[i].object);
      if (id >= 0) best[id] = std::max(best[id], static_cast<double>(n - i));
    }
  } else {
    for (const RegionRanking& r : rankings)
      for (const ObjectScore& o : r.objects) {
        const int id = model.findObject(o.object);
        if (id >= 0) best[id] = std::max(best[id], static_cast<double>(o.score));
      }
  }
  std::vector<int> order = allOrWanted(model, wanted);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return best[a] > best[b]; });
  return order;
}

std::vector<int> rankedObjectSet(const std::vector<RegionRanking>& rankings, const Model& model,
                                 const std::vector<int>& wanted) {
  std::vector<bool> listed(model.objects.size(), false);
  for (const RegionRanking& r : rankings)
    for (const ObjectScore& o : r.objects) {
      const int id = model.findObject(o.object);
      if (id >= 0) listed[id] = true;
    }
  std::vector<int> out;
  for (int id : allOrWanted(model, wanted))
    if (listed[id]) out.push_back(id);
  return out;
}

std::vector<Match> keepRankedMatches(const std::vector<Match>& matches, const std::vector<RegionRanking>& rankings,
                                     const Model& model) {
  std::vector<Match> out;
  for (const Match& m : matches) {
    const std::string& name = model.objects.at(m.object_id).name;
    const bool keep = std::any_of(rankings.begin(), rankings.end(), [&](const RegionRanking& r) {
      return (r.wholeFrame() || inRegion(m.box, r.box)) &&
             std::any_of(r.objects.begin(), r.objects.end(), [&](const ObjectScore& o) { return o.object == name; });
    });
    if (keep) out.push_back(m);
  }
  return out;
}

namespace {

// The maps `source` gives for `area`; a source that gives none is the caller's error.
const FeaturePyramid& mapsOf(const PyramidSource& source, const cv::Rect& area, std::shared_ptr<const FeaturePyramid>& hold) {
  hold = source(area);
  if (!hold) throw std::invalid_argument("the pyramid source gave no maps");
  return *hold;
}

// First-match search under one ranking: its objects in its order (then the unlisted wanted ones),
// stopping at a match once the objects tried hold opt.rank_confidence of the listed scores or
// every listed object has been tried. `o` carries the regions; counts add to `total`.
std::vector<Match> firstMatchRanked(const Matcher& matcher, const PyramidSource& source, cv::Size frame,
                                    MatchOptions o, const RegionRanking& ranking, const std::vector<int>& wanted,
                                    MatchTimings& total) {
  const Model& model = matcher.model();
  std::vector<double> score(model.objects.size(), 0.0);
  std::vector<bool> listed(model.objects.size(), false);
  double sum = 0;
  for (const ObjectScore& s : ranking.objects) {
    const int id = model.findObject(s.object);
    if (id < 0 || listed[id]) continue;
    listed[id] = true;
    score[id] = std::max(0.0, static_cast<double>(s.score));
    sum += score[id];
  }
  const std::vector<int> order = rankedObjectOrder({ranking}, model, wanted);
  size_t listed_left = 0;
  for (int id : order) listed_left += listed[id];
  o.search = SearchMode::All;
  std::vector<Match> found;
  double held = 0;
  for (int id : order) {
    o.objects = {id};
    MatchTimings t;
    std::shared_ptr<const FeaturePyramid> maps;  // of this object's templates
    const std::vector<Match> m =
        matcher.match(mapsOf(source, matcher.searchArea(frame, o.regions, o.method, o.objects), maps), o, &t);
    total.addCounts(t);
    found.insert(found.end(), m.begin(), m.end());
    held += score[id];
    if (listed[id]) --listed_left;
    const bool sure = listed_left == 0 || sum <= 0 || held >= o.rank_confidence * sum;
    if (!found.empty() && sure) break;
  }
  return found;
}

}  // namespace

std::vector<Match> matchRanked(const Matcher& matcher, const FeaturePyramid& pyramid, const MatchOptions& opt,
                               const std::vector<RegionRanking>& rankings, MatchTimings* timings) {
  // The pyramid covers whatever is asked (the whole frame, or the caller's searchArea).
  const cv::Size frame = pyramid.size() + cv::Size(pyramid.origin.x, pyramid.origin.y);
  const std::shared_ptr<const FeaturePyramid> held(&pyramid, [](const FeaturePyramid*) {});  // not owned
  return matchRanked(matcher, [&](const cv::Rect&) { return held; }, frame, opt, rankings, timings);
}

std::vector<Match> matchRanked(const Matcher& matcher, const PyramidSource& source, cv::Size frame,
                               const MatchOptions& opt, const std::vector<RegionRanking>& rankings,
                               MatchTimings* timings) {
  if (!(opt.rank_confidence >= 0 && opt.rank_confidence <= 1))
    throw std::invalid_argument("rank confidence must be 0..1");
  const Model& model = matcher.model();
  // The maps of the objects a search may match (all when none are named) in its regions.
  std::shared_ptr<const FeaturePyramid> maps;
  auto mapsFor = [&](const MatchOptions& o) -> const FeaturePyramid& {
    return mapsOf(source, matcher.searchArea(frame, o.regions, o.method, o.objects), maps);
  };
  if (opt.search == SearchMode::All || rankings.empty()) return matcher.match(mapsFor(opt), opt, timings);
  const bool whole = std::any_of(rankings.begin(), rankings.end(), [](const RegionRanking& r) { return r.wholeFrame(); });
  MatchOptions o = opt;
  if (opt.search == SearchMode::Ranked) {
    o.objects = rankedObjectSet(rankings, model, opt.objects);
    if (o.objects.empty()) {  // the rankings list none of the wanted objects: nothing to match
      if (timings) *timings = MatchTimings();
      return {};
    }
    if (!whole)
      for (const RegionRanking& r : rankings) o.regions.push_back(r.box);
    return keepRankedMatches(matcher.match(mapsFor(o), o, timings), rankings, model);
  }
  // First match: the whole frame's ranking alone, else region by region.
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Match> all;
  MatchTimings total;
  if (whole) {
    all = firstMatchRanked(matcher, source, frame, o, *std::find_if(rankings.begin(), rankings.end(),
                                                               [](const RegionRanking& r) { return r.wholeFrame(); }),
                           opt.objects, total);
  } else {
    // Every region tries its first object: their maps in one build before the searches.
    cv::Rect first;
    for (const RegionRanking& r : rankings) {
      const std::vector<int> own = rankedObjectOrder({r}, model, opt.objects);
      if (!own.empty()) first |= matcher.searchArea(frame, {r.box}, o.method, {own[0]});
    }
    if (!first.empty()) mapsOf(source, first, maps);
    for (const RegionRanking& r : rankings) {
      o.regions = {r.box};
      for (const Match& m : firstMatchRanked(matcher, source, frame, o, r, opt.objects, total))
        if (std::none_of(all.begin(), all.end(), [&](const Match& a) {
              return a.template_id == m.template_id && a.x == m.x && a.y == m.y;
            }))
          all.push_back(m);
    }
  }
  std::stable_sort(all.begin(), all.end(), [](const Match& a, const Match& b) { return a.score > b.score; });
  if (opt.max_detections > 0 && all.size() > static_cast<size_t>(opt.max_detections))
    all.resize(static_cast<size_t>(opt.max_detections));  // over every object and region tried
  if (timings) {
    *timings = total;
    timings->matching_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  return all;
}

PyramidSource buildingSource(PyramidBuilder& builder, const cv::Mat& image, const cv::Mat& color,
                             PyramidTimings* timings) {
  auto last = std::make_shared<std::shared_ptr<const FeaturePyramid>>();
  auto covered = std::make_shared<cv::Rect>();
  if (timings) *timings = PyramidTimings();
  auto misses = std::make_shared<int>(0);
  return [&builder, image, color, timings, last, covered, misses](const cv::Rect& asked) {
    const cv::Rect area = asked & cv::Rect(cv::Point(), image.size());
    if (*last && (area & *covered) == area) return *last;
    // A miss: the union of the two (aligned corners stay aligned), or the whole frame once the
    // union is half of it or parts keep missing (a third miss), so that scattered regions cost at
    // most about two builds of the frame. matchRanked asks for every region's first object at once.
    cv::Rect want = area;
    if (*last) {
      want = area | *covered;
      if (++*misses > 2 || 2 * want.area() >= image.size().area()) want = cv::Rect(cv::Point(), image.size());
    }
    PyramidTimings t;
    *last = builder.build(image, &t, color, want);
    *covered = want.empty() ? cv::Rect(cv::Point(), image.size()) : want & cv::Rect(cv::Point(), image.size());
    if (timings) {
      timings->gradients_ms += t.gradients_ms;
      timings->response_ms += t.response_ms;
      timings->color_ms += t.color_ms;
    }
    return *last;
  };
}

cv::Rect rankedSearchArea(const Matcher& matcher, cv::Size frame, const MatchOptions& opt,
                          const std::vector<RegionRanking>& rankings) {
  std::vector<cv::Rect2d> regions = opt.regions;
  const bool whole = std::any_of(rankings.begin(), rankings.end(), [](const RegionRanking& r) { return r.wholeFrame(); });
  if (opt.search != SearchMode::All && !rankings.empty() && !whole) {
    if (opt.search == SearchMode::FirstMatch) regions.clear();  // each region's box replaces them
    for (const RegionRanking& r : rankings) regions.push_back(r.box);
  }
  return matcher.searchArea(frame, regions, opt.method);
}

struct Ranker::Impl {
  std::mutex mutex;  // cv::dnn::Net::forward changes the net: one call at a time
  cv::dnn::Net net;
};

Ranker::Ranker(const std::string& descriptor_path)
    : desc_(RankerDescription::load(descriptor_path)), impl_(std::make_unique<Impl>()) {
  if (!fs::is_regular_file(desc_.network)) fail(desc_.network, "the ranking network named by " + desc_.path + " is missing");
  try {
    impl_->net = cv::dnn::readNetFromONNX(desc_.network);
  } catch (const cv::Exception& e) {
    fail(desc_.network, std::string("not an ONNX network OpenCV can read (") + e.err + ")");
  }
  if (impl_->net.empty()) fail(desc_.network, "not an ONNX network OpenCV can read");
  impl_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  impl_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  // One trial run: a network whose embedding does not fit the prototypes fails now, not mid-stream.
  const cv::Mat probe(desc_.input_size, desc_.input_size, CV_8UC3, cv::Scalar(128, 128, 128));
  cv::Mat e;
  try {
    e = embed({probe});
  } catch (const cv::Exception& ex) {
    fail(desc_.network, std::string("the network does not run on a ") + std::to_string(desc_.input_size) + "x" +
                            std::to_string(desc_.input_size) + " input (" + ex.err + ")");
  }
  if (e.cols != desc_.embedding)
    fail(desc_.network, "the network gives embeddings of " + std::to_string(e.cols) + " values, the descriptor " +
                            desc_.path + " says " + std::to_string(desc_.embedding));
}

Ranker::~Ranker() = default;

cv::Mat Ranker::embed(const std::vector<cv::Mat>& crops) const {
  if (crops.empty()) return cv::Mat(0, desc_.embedding, CV_32F);
  const int s = desc_.input_size;
  const int sizes[] = {static_cast<int>(crops.size()), 3, s, s};
  cv::Mat blob(4, sizes, CV_32F);
  for (size_t n = 0; n < crops.size(); ++n) {
    const cv::Mat& c = crops[n];
    if (c.rows != s || c.cols != s || c.type() != CV_8UC3)
      throw std::invalid_argument("Ranker::embed: crops must be " + std::to_string(s) + "x" + std::to_string(s) +
                                  " BGR (rankingCrop)");
    cv::Mat ch[3];
    cv::split(c, ch);
    for (int k = 0; k < 3; ++k) {
      // Network channel k: RGB order takes BGR plane 2 - k.
      const cv::Mat& plane = ch[desc_.rgb ? 2 - k : k];
      cv::Mat dst(s, s, CV_32F, blob.ptr<float>(static_cast<int>(n), k));
      plane.convertTo(dst, CV_32F, 1.0 / (255.0 * desc_.stddev[k]), -desc_.mean[k] / desc_.stddev[k]);
    }
  }
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->net.setInput(blob);
  cv::Mat out = impl_->net.forward();
  return out.reshape(1, static_cast<int>(crops.size())).clone();
}

std::vector<std::vector<ObjectScore>> Ranker::score(const std::vector<cv::Mat>& crops,
                                                    const std::vector<std::string>& objects) const {
  std::vector<int> rows;
  if (objects.empty()) {
    for (size_t i = 0; i < desc_.objects.size(); ++i) rows.push_back(static_cast<int>(i));
  } else {
    for (const std::string& o : objects) {
      const auto it = std::find(desc_.objects.begin(), desc_.objects.end(), o);
      if (it != desc_.objects.end()) rows.push_back(static_cast<int>(it - desc_.objects.begin()));
    }
  }
  const cv::Mat e = embed(crops);
  std::vector<std::vector<ObjectScore>> out(crops.size());
  for (int n = 0; n < e.rows; ++n) {
    const double norm = cv::norm(e.row(n));
    std::vector<double> logits;
    for (int r : rows) logits.push_back(norm > 0 ? desc_.scale * e.row(n).dot(desc_.prototypes.row(r)) / norm : 0.0);
    const double top = logits.empty() ? 0 : *std::max_element(logits.begin(), logits.end());
    double sum = 0;
    for (double& l : logits) sum += (l = std::exp(l - top));
    for (size_t i = 0; i < rows.size(); ++i)
      out[n].push_back({desc_.objects[rows[i]], static_cast<float>(logits[i] / sum)});
    std::stable_sort(out[n].begin(), out[n].end(),
                     [](const ObjectScore& a, const ObjectScore& b) { return a.score > b.score; });
  }
  return out;
}

std::vector<std::vector<ObjectScore>> Ranker::rank(const cv::Mat& image, const std::vector<cv::Rect2d>& boxes,
                                                   const std::vector<std::string>& objects) const {
  std::vector<cv::Mat> crops;
  for (const cv::Rect2d& b : boxes) {
    const bool whole = b.width <= 0 || b.height <= 0;
    crops.push_back(rankingCrop(image, whole ? cv::Rect2d(0, 0, image.cols, image.rows) : b,
                                whole ? 1.0 : desc_.context, desc_.input_size));
  }
  return score(crops, objects);
}

std::vector<ObjectScore> Ranker::rank(const cv::Mat& image, const cv::Rect2d& box,
                                      const std::vector<std::string>& objects) const {
  return rank(image, std::vector<cv::Rect2d>{box}, objects).front();
}

}  // namespace dtt
