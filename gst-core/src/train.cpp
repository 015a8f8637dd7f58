#include "dtt/train.hpp"

#include "dtt/color.hpp"

#include "dtt/gradient.hpp"
#include "dtt/matcher.hpp"
#include "dtt/pyramid.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace dtt {
namespace {

constexpr int kMinFeatures = 8;

struct Candidate {
  int x, y;
  uint8_t label;
  float mag;
};

using View = ViewTemplate;

int labelOf(uint8_t mask) { return mask ? __builtin_ctz(mask) : -1; }

}  // namespace

std::vector<Feature> selectFeatures(const cv::Mat& quantized, const cv::Mat& magnitude,
                                    const cv::Mat& mask, float min_magnitude, int num_features,
                                    int per_cell) {
  CV_Assert(quantized.type() == CV_8U && magnitude.type() == CV_32F && mask.type() == CV_8U);
  CV_Assert(quantized.size() == magnitude.size() && quantized.size() == mask.size());
  std::vector<Feature> out;
  if (num_features <= 0) return out;
  // The silhouette's own edges lie on the mask border, so look slightly outside it too.
  cv::Mat region;
  cv::dilate(mask, region, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  std::vector<Candidate> cands;
  cv::Rect box;
  for (int y = 0; y < mask.rows; ++y) {
    const uint8_t* q = quantized.ptr<uint8_t>(y);
    const float* m = magnitude.ptr<float>(y);
    const uint8_t* r = region.ptr<uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x)
      if (r[x] && q[x] && m[x] >= min_magnitude)
        cands.push_back({x, y, static_cast<uint8_t>(labelOf(q[x])), m[x]});
  }
  if (cands.empty()) return out;
  std::stable_sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) { return a.mag > b.mag; });
  int x0 = mask.cols, y0 = mask.rows, x1 = 0, y1 = 0;
  for (const Candidate& c : cands) {
    x0 = std::min(x0, c.x); y0 = std::min(y0, c.y);
    x1 = std::max(x1, c.x); y1 = std::max(y1, c.y);
  }
  per_cell = std::clamp(per_cell, 1, num_features);
  // Grow the cell until the strongest distinct orientations per cell fit in num_features.
  const double area = static_cast<double>(x1 - x0 + 1) * (y1 - y0 + 1);
  int cell = std::max(1, static_cast<int>(std::sqrt(area * per_cell / num_features) * 0.5));
  std::vector<uint8_t> taken, count;
  const int extent = std::max(x1 - x0, y1 - y0) + 1;
  for (;; cell = std::max(cell + 1, static_cast<int>(cell * 1.1))) {
    const int cw = (x1 - x0) / cell + 1, ch = (y1 - y0) / cell + 1;
    taken.assign(static_cast<size_t>(cw) * ch * kNumOrientations, 0);
    count.assign(static_cast<size_t>(cw) * ch, 0);
    out.clear();
    for (const Candidate& c : cands) {
      const size_t ci = static_cast<size_t>((c.y - y0) / cell) * cw + (c.x - x0) / cell;
      if (count[ci] >= per_cell || taken[ci * kNumOrientations + c.label]) continue;
      taken[ci * kNumOrientations + c.label] = 1;
      ++count[ci];
      out.push_back({static_cast<int16_t>(c.x), static_cast<int16_t>(c.y), c.label});
    }
    if (static_cast<int>(out.size()) <= num_features) break;
    if (cell >= extent) {  // one cell holds everything: keep the strongest (out is sorted)
      out.resize(num_features);
      break;
    }
  }
  return out;
}

namespace {

// Builds the template of one view; `anchor` is the rotation centre in the view's coordinates.
std::optional<View> makeView(const cv::Mat& image, const cv::Mat& mask, const Params& params,
                             const FeatureParams& fp, cv::Point2f anchor) {
  const cv::Rect bbox = cv::boundingRect(mask);
  if (bbox.area() == 0) return std::nullopt;
  const int L = params.levels();
  const int align = 1 << (L - 1);
  // Crop around the object, aligned so that pyramid pixels line up with the full image's.
  const int margin = 8 + 2 * align;
  const int cx0 = std::max(0, (bbox.x - margin) / align * align);
  const int cy0 = std::max(0, (bbox.y - margin) / align * align);
  const int cx1 = std::min(image.cols, bbox.br().x + margin);
  const int cy1 = std::min(image.rows, bbox.br().y + margin);
  const cv::Rect crop(cx0, cy0, cx1 - cx0, cy1 - cy0);
  cv::Mat img = image(crop), msk = mask(crop);

  std::vector<std::vector<Feature>> feats(L);
  View v;
  cv::Mat level_img = img;
  for (int l = 0; l < L; ++l) {
    if (l > 0) {
      cv::Mat down;
      cv::pyrDown(level_img, down);
      level_img = down;
    }
    cv::Mat level_mask;
    cv::resize(msk, level_mask, level_img.size(), 0, 0, cv::INTER_NEAREST);
    cv::Mat q, mag;
    quantizedOrientations(level_img, params.blur_ksize, params.weak_threshold, params.vote_min, q, &mag);
    feats[l] = selectFeatures(q, mag, level_mask, params.strong_threshold, fp.num_features, fp.per_cell);
    if (static_cast<int>(feats[l].size()) < kMinFeatures)  // low contrast: fall back to weak edges
      feats[l] = selectFeatures(q, mag, level_mask, params.weak_threshold, fp.num_features, fp.per_cell);
    if (static_cast<int>(feats[l].size()) < kMinFeatures) return std::nullopt;
    if (l == 0) {
      v.maps0.T = params.T[0];
      v.maps0.size = q.size();
      v.maps0.quantized = q;
      cv::Mat s;
      spread(q, params.T[0], s);
      computeResponseMaps(s, v.maps0.response);
    }
  }
  // Level-0 origin: the top-left of everything, rounded down so that origin >> l is exact.
  int ox = bbox.x - cx0, oy = bbox.y - cy0;
  for (int l = 0; l < L; ++l)
    for (const Feature& f : feats[l]) {
      ox = std::min(ox, f.x << l);
      oy = std::min(oy, f.y << l);
    }
  ox = ox / align * align;
  oy = oy / align * align;
  Template& t = v.tpl;
  t.levels.resize(L);
  for (int l = 0; l < L; ++l) {
    TemplateLevel& tl = t.levels[l];
    tl.width = tl.height = 1;
    for (Feature f : feats[l]) {
      f.x = static_cast<int16_t>(f.x - (ox >> l));
      f.y = static_cast<int16_t>(f.y - (oy >> l));
      tl.width = std::max(tl.width, f.x + 1);
      tl.height = std::max(tl.height, f.y + 1);
      tl.features.push_back(f);
    }
  }
  t.box = cv::Rect(bbox.x - cx0 - ox, bbox.y - cy0 - oy, bbox.width, bbox.height);
  t.colors = sampleColors(img, msk, cv::Point(ox, oy));
  v.origin0 = cv::Point(ox, oy);
  v.crop = crop;
  v.anchor = cv::Point2f(anchor.x - cx0 - ox, anchor.y - cy0 - oy);
  return v;
}

cv::Mat toMask(const cv::Mat& mask) {
  cv::Mat m;
  if (mask.channels() != 1) cv::cvtColor(mask, m, cv::COLOR_BGR2GRAY);
  else m = mask;
  if (m.depth() != CV_8U) m.convertTo(m, CV_8U);
  return m > 0;
}

cv::Mat toImage(const cv::Mat& image) {
  if (image.depth() != CV_8U) throw std::invalid_argument("image must be 8-bit");
  if (image.channels() == 4) {
    cv::Mat bgr;
    cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
    return bgr;
  }
  if (image.channels() != 1 && image.channels() != 3) throw std::invalid_argument("image must be GRAY, BGR or BGRA");
  return image;
}

float angleDiff(float a, float b) {
  float d = std::fmod(std::fabs(a - b), 360.0f);
  return d > 180 ? 360 - d : d;
}

}  // namespace

std::optional<ViewTemplate> makeViewTemplate(const cv::Mat& image, const cv::Mat& mask, const Params& params,
                                             const FeatureParams& fp) {
  if (image.empty() || mask.empty() || image.size() != mask.size())
    throw std::invalid_argument("image and mask must be non-empty and the same size");
  const cv::Mat m = toMask(mask);
  const cv::Rect b = cv::boundingRect(m);
  return makeView(toImage(image), m, params, fp, cv::Point2f(b.x + b.width * 0.5f, b.y + b.height * 0.5f));
}

std::optional<Template> makeTemplate(const cv::Mat& image, const cv::Mat& mask, const Params& params,
                                     const FeatureParams& fp) {
  if (image.empty() || mask.empty() || image.size() != mask.size())
    throw std::invalid_argument("image and mask must be non-empty and the same size");
  auto v = makeView(toImage(image), toMask(mask), params, fp, cv::Point2f(0, 0));
  if (!v) return std::nullopt;
  return v->tpl;
}

std::vector<float> Range::values() const {
  std::vector<float> v;
  for (int i = 0;; ++i) {
    const float x = min + i * step;
    if (x > max + 1e-4f * step) break;
    v.push_back(x);
  }
  return v;
}

float templateSimilarity(const TemplateLevel& a, const LevelMaps& maps, int x, int y) {
  float best = 0;
  for (int dy = -2; dy <= 2; ++dy)
    for (int dx = -2; dx <= 2; ++dx) best = std::max(best, Matcher::scoreAt(a, maps, x + dx, y + dy));
  return best;
}

cv::Mat autoMask(const cv::Mat& input) {
  cv::Mat image = toImage(input);
  if (image.channels() == 1) cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
  // Background colour and spread from the image border.
  std::vector<cv::Vec3b> border;
  for (int x = 0; x < image.cols; ++x) {
    border.push_back(image.at<cv::Vec3b>(0, x));
    border.push_back(image.at<cv::Vec3b>(image.rows - 1, x));
  }
  for (int y = 0; y < image.rows; ++y) {
    border.push_back(image.at<cv::Vec3b>(y, 0));
    border.push_back(image.at<cv::Vec3b>(y, image.cols - 1));
  }
  cv::Vec3f bg;
  float spreadv = 0;
  for (int c = 0; c < 3; ++c) {
    std::vector<uint8_t> ch;
    for (const auto& p : border) ch.push_back(p[c]);
    std::nth_element(ch.begin(), ch.begin() + ch.size() / 2, ch.end());
    bg[c] = ch[ch.size() / 2];
    std::vector<float> dev;
    for (uint8_t v : ch) dev.push_back(std::fabs(v - bg[c]));
    std::nth_element(dev.begin(), dev.begin() + dev.size() * 9 / 10, dev.end());
    spreadv = std::max(spreadv, dev[dev.size() * 9 / 10]);
  }
  // Distance to the background colour; the cut sits halfway between background and object
  // (Otsu), but never inside the background's own noise.
  cv::Mat dist(image.size(), CV_8U);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
      float d = 0;
      for (int c = 0; c < 3; ++c) d = std::max(d, std::fabs(p[c] - bg[c]));
      dist.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(d);
    }
  cv::Mat fg;
  const double otsu = cv::threshold(dist, fg, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
  const double thr = std::max({otsu, 2.5 * spreadv, 12.0});
  cv::threshold(dist, fg, thr, 255, cv::THRESH_BINARY);
  const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5));
  cv::morphologyEx(fg, fg, cv::MORPH_CLOSE, k);
  cv::morphologyEx(fg, fg, cv::MORPH_OPEN, k);
  // Keep the largest component, with its holes filled.
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(fg, labels, stats, centroids, 8);
  int best = 0, best_area = 0;
  for (int i = 1; i < n; ++i)
    if (stats.at<int>(i, cv::CC_STAT_AREA) > best_area) { best_area = stats.at<int>(i, cv::CC_STAT_AREA); best = i; }
  cv::Mat mask = cv::Mat::zeros(image.size(), CV_8U);
  if (best == 0) return mask;
  mask = labels == best;
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  cv::drawContours(mask, contours, -1, cv::Scalar(255), cv::FILLED);
  return mask;
}

TrainStats trainFromImage(Model& model, int object_id, const cv::Mat& image_in, const cv::Mat& mask_in,
                          const TrainOptions& opt, const ProgressFn& progress) {
  if (image_in.empty() || mask_in.empty()) throw std::invalid_argument("empty image or mask");
  if (image_in.size() != mask_in.size()) throw std::invalid_argument("image and mask differ in size");
  if (object_id < 0 || object_id >= static_cast<int>(model.objects.size()))
    throw std::invalid_argument("unknown object id");
  const std::string perr = model.params.validate();
  if (!perr.empty()) throw std::invalid_argument(perr);
  const cv::Mat image = toImage(image_in);
  const cv::Mat mask = toMask(mask_in);
  const cv::Rect bbox = cv::boundingRect(mask);
  if (bbox.area() == 0) throw std::invalid_argument("the mask is empty");

  // Work on a square crop around the object big enough for any rotation.
  const float max_scale = std::max(opt.scales.max, opt.scales.min);
  const int half = static_cast<int>(std::ceil(0.5 * std::hypot(bbox.width, bbox.height) * std::max(1.0f, max_scale))) + 16;
  const cv::Point2f centre(bbox.x + bbox.width * 0.5f, bbox.y + bbox.height * 0.5f);
  cv::Mat src_img, src_mask;
  const cv::Rect src_rect(static_cast<int>(centre.x) - half, static_cast<int>(centre.y) - half, 2 * half, 2 * half);
  cv::copyMakeBorder(image, src_img, std::max(0, -src_rect.y), std::max(0, src_rect.br().y - image.rows),
                     std::max(0, -src_rect.x), std::max(0, src_rect.br().x - image.cols), cv::BORDER_REPLICATE);
  cv::copyMakeBorder(mask, src_mask, std::max(0, -src_rect.y), std::max(0, src_rect.br().y - image.rows),
                     std::max(0, -src_rect.x), std::max(0, src_rect.br().x - image.cols), cv::BORDER_CONSTANT, 0);
  // After padding, the original pixel (x, y) sits at (x + px, y + py).
  const int px = std::max(0, -src_rect.x), py = std::max(0, -src_rect.y);
  const cv::Rect take(src_rect.x + px, src_rect.y + py, 2 * half, 2 * half);
  src_img = src_img(take).clone();
  src_mask = src_mask(take).clone();
  const cv::Point2f c(static_cast<float>(half), static_cast<float>(half));

  // The part's shape, in coordinates about the rotation centre (the crop's centre pixel).
  const int shape_id = static_cast<int>(model.shapes.size());
  model.shapes.push_back(makeObjectShape(image, mask, cv::Point2f(static_cast<float>(src_rect.x + half),
                                                                 static_cast<float>(src_rect.y + half))));
  model.shapes.back().object_id = object_id;

  const std::vector<float> rotations = opt.rotations.values();
  const std::vector<float> scales = opt.scales.values();
  const int total = static_cast<int>(rotations.size() * scales.size());
  TrainStats st;
  struct Kept { int id; float rot, scale; cv::Point2f anchor; };
  std::vector<Kept> kept;
  const float log_step = scales.size() > 1 ? std::log(scales[1] / scales[0]) : 1.0f;
  int view_id = 0;
  for (float s : scales) {
    for (float r : rotations) {
      ++st.generated;
      const int this_view = view_id++;
      if (s <= 0) { ++st.rejected_weak; continue; }
      const int out = static_cast<int>(std::ceil(2 * half * std::max(1.0f, s)));
      cv::Mat M = cv::getRotationMatrix2D(c, r, s);
      M.at<double>(0, 2) += out * 0.5 - c.x;
      M.at<double>(1, 2) += out * 0.5 - c.y;
      cv::Mat vimg, vmask;
      cv::warpAffine(src_img, vimg, M, cv::Size(out, out), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
      cv::warpAffine(src_mask, vmask, M, cv::Size(out, out), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
      auto v = makeView(vimg, vmask, model.params, opt.features, cv::Point2f(out * 0.5f, out * 0.5f));
      if (!v) {
        ++st.rejected_weak;
      } else {
        bool similar = false;
        for (const Kept& k : kept) {
          // Neighbours within a fixed angle, so the kept count depends on the views, not the step.
          if (angleDiff(k.rot, r) > std::max(3 * opt.rotations.step, 10.0f) + 1e-3f) continue;
          if (std::fabs(std::log(k.scale / s)) > 1.5f * std::fabs(log_step) + 1e-4f) continue;
          const Template& kt = model.templates[k.id];
          const cv::Point2f at = cv::Point2f(v->origin0) + v->anchor - k.anchor;
          const float sim = templateSimilarity(kt.levels[0], v->maps0, static_cast<int>(std::lround(at.x)),
                                               static_cast<int>(std::lround(at.y)));
          if (sim >= 100.0f - opt.min_difference) { similar = true; break; }
        }
        if (similar) {
          ++st.rejected_similar;
        } else {
          Template t = std::move(v->tpl);
          // The rotation centre: where refinement jitters the view about, and what cascades align
          // a cluster's templates on (dtt/cascade.hpp).
          t.anchor = v->anchor;
          if (opt.refine) opt.refine(t, vimg, vmask, v->origin0);
          t.object_id = object_id;
          t.view_id = this_view;
          t.rotation = r;
          t.scale = s;
          t.shape_id = shape_id;
          const int id = model.addTemplate(std::move(t));
          kept.push_back({id, r, s, v->anchor});
          ++st.kept;
        }
      }
      if (progress) progress(st.generated, total);
    }
  }
  return st;
}

}  // namespace dtt
