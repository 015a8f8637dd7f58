// Model file: a fixed header (magic, version, payload size, CRC-32) followed by tagged chunks.
// Readers skip chunks they do not know, so later versions can add chunks (SVM weights,
// clusters, cascades) without breaking older files.
#include "dtt/atomic_file.hpp"
#include "dtt/model.hpp"

#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <sys/stat.h>

namespace dtt {
namespace {

constexpr char kMagic[8] = {'D', 'T', 'T', 'M', 'O', 'D', 'E', 'L'};
constexpr uint32_t kHeaderSize = 32;

constexpr uint32_t fourcc(const char (&s)[5]) {
  return uint32_t(uint8_t(s[0])) | uint32_t(uint8_t(s[1])) << 8 | uint32_t(uint8_t(s[2])) << 16 |
         uint32_t(uint8_t(s[3])) << 24;
}
constexpr uint32_t kParams = fourcc("PARM");
constexpr uint32_t kObjects = fourcc("OBJS");
constexpr uint32_t kTemplates = fourcc("TMPL");
constexpr uint32_t kCamera = fourcc("CAMR");
constexpr uint32_t kColors = fourcc("COLR");  // colour-check samples (optional)
constexpr uint32_t kCascades = fourcc("CASC");  // DTT-OPT clusters and cascades (optional)
constexpr uint32_t kCalibration = fourcc("TCAL");  // calibrated scores per template (optional)
constexpr uint32_t kShapes = fourcc("SHAP");  // image-learnt parts' shapes, and which templates use them (optional)

// The version of each chunk this build writes and reads. A reader refuses a known chunk at a newer
// version (its layout may have changed), and skips chunks it does not know.
constexpr uint32_t kChunkVersion = 1;  // PARM, OBJS, TMPL, CAMR, COLR, CASC, TCAL, SHAP

std::string tagName(uint32_t tag) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((tag >> (8 * i)) & 0xff);
    s[i] = c >= 32 && c < 127 ? c : '?';
  }
  return s;
}

class Writer {
 public:
  template <typename T>
  void put(T v) {
    const size_t n = buf_.size();
    buf_.resize(n + sizeof(T));
    std::memcpy(&buf_[n], &v, sizeof(T));  // little-endian hosts only (x86-64, arm64)
  }
  void str(const std::string& s) {
    put<uint32_t>(static_cast<uint32_t>(s.size()));
    buf_.insert(buf_.end(), s.begin(), s.end());
  }
  size_t beginChunk(uint32_t tag, uint32_t version) {
    put(tag);
    put(version);
    put<uint64_t>(0);
    return buf_.size();
  }
  void endChunk(size_t start) {
    const uint64_t size = buf_.size() - start;
    std::memcpy(&buf_[start - sizeof(uint64_t)], &size, sizeof(size));
  }
  std::vector<char>& bytes() { return buf_; }

 private:
  std::vector<char> buf_;
};

class Reader {
 public:
  Reader(const char* p, size_t n, const std::string& file, const char* what)
      : p_(p), n_(n), file_(file), what_(what) {}
  template <typename T>
  T get() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, p_ + off_, sizeof(T));
    off_ += sizeof(T);
    return v;
  }
  std::string str() {
    const uint32_t len = get<uint32_t>();
    need(len);
    std::string s(p_ + off_, len);
    off_ += len;
    return s;
  }
  void need(size_t k) const {
    if (k > n_ - off_) fail("ends early");
  }
  size_t left() const { return n_ - off_; }
  void skip(size_t k) {
    need(k);
    off_ += k;
  }
  [[noreturn]] void fail(const std::string& why) const {
    throw ModelError(file_ + ": corrupt " + what_ + " section: " + why);
  }

 private:
  const char* p_;
  size_t n_, off_ = 0;
  const std::string& file_;
  const char* what_;
};

std::vector<char> serialize(const Model& m) {
  Writer w;
  size_t c = w.beginChunk(kParams, kChunkVersion);
  w.put<float>(m.params.weak_threshold);
  w.put<float>(m.params.strong_threshold);
  w.put<int32_t>(m.params.vote_min);
  w.put<int32_t>(m.params.blur_ksize);
  w.put<uint32_t>(static_cast<uint32_t>(m.params.T.size()));
  for (int t : m.params.T) w.put<int32_t>(t);
  w.endChunk(c);

  c = w.beginChunk(kObjects, kChunkVersion);
  w.put<uint32_t>(static_cast<uint32_t>(m.objects.size()));
  for (const ObjectInfo& o : m.objects) {
    w.str(o.name);
    w.str(o.source);
  }
  w.endChunk(c);

  c = w.beginChunk(kTemplates, kChunkVersion);
  w.put<uint32_t>(static_cast<uint32_t>(m.templates.size()));
  for (const Template& t : m.templates) {
    w.put<int32_t>(t.object_id);
    w.put<int32_t>(t.view_id);
    w.put<float>(t.rotation);
    w.put<float>(t.scale);
    w.put<int32_t>(t.box.x);
    w.put<int32_t>(t.box.y);
    w.put<int32_t>(t.box.width);
    w.put<int32_t>(t.box.height);
    w.put<uint8_t>(t.pose.valid ? 1 : 0);
    for (int i = 0; i < 9; ++i) w.put<double>(t.pose.R.val[i]);
    for (int i = 0; i < 3; ++i) w.put<double>(t.pose.t[i]);
    w.put<float>(t.anchor.x);
    w.put<float>(t.anchor.y);
    w.put<uint32_t>(static_cast<uint32_t>(t.levels.size()));
    for (const TemplateLevel& l : t.levels) {
      w.put<uint8_t>(static_cast<uint8_t>(l.modality));
      w.put<int32_t>(l.width);
      w.put<int32_t>(l.height);
      w.put<uint32_t>(static_cast<uint32_t>(l.features.size()));
      for (const Feature& f : l.features) {
        w.put<int16_t>(f.x);
        w.put<int16_t>(f.y);
        w.put<uint8_t>(f.label);
      }
    }
  }
  w.endChunk(c);

  const bool any_colors =
      std::any_of(m.templates.begin(), m.templates.end(), [](const Template& t) { return !t.colors.empty(); });
  if (any_colors) {
    c = w.beginChunk(kColors, kChunkVersion);
    uint32_t with = 0;
    for (const Template& t : m.templates) with += t.colors.empty() ? 0 : 1;
    w.put<uint32_t>(with);
    for (size_t i = 0; i < m.templates.size(); ++i) {
      const auto& cs = m.templates[i].colors;
      if (cs.empty()) continue;
      w.put<uint32_t>(static_cast<uint32_t>(i));
      w.put<uint32_t>(static_cast<uint32_t>(cs.size()));
      for (const ColorSample& s : cs) {
        w.put<int16_t>(s.x);
        w.put<int16_t>(s.y);
        w.put<uint8_t>(s.color);
      }
    }
    w.endChunk(c);
  }

  if (!m.calibration.empty()) {
    c = w.beginChunk(kCalibration, kChunkVersion);
    w.put<uint32_t>(static_cast<uint32_t>(m.calibration.size()));
    for (const ScoreCalibration& k : m.calibration) {
      w.put<float>(k.a);
      w.put<float>(k.b);
    }
    w.endChunk(c);
  }

  if (!m.cascades.empty()) {
    c = w.beginChunk(kCascades, kChunkVersion);
    w.put<uint32_t>(static_cast<uint32_t>(m.cascades.size()));
    for (const Cascade& k : m.cascades) {
      w.put<int32_t>(k.object_id);
      w.put<uint32_t>(static_cast<uint32_t>(k.members.size()));
      for (int id : k.members) w.put<int32_t>(id);
      w.put<uint32_t>(static_cast<uint32_t>(k.stages.size()));
      for (const CascadeStage& st : k.stages) {
        w.put<int32_t>(st.template_id);
        w.put<float>(st.tau);
        w.put<float>(st.alpha);
        w.put<float>(st.reject);
      }
    }
    w.endChunk(c);
  }

  if (!m.shapes.empty()) {
    // Shapes (object, rotated box, outline, edge points), then every template's shape index.
    c = w.beginChunk(kShapes, kChunkVersion);
    w.put<uint32_t>(static_cast<uint32_t>(m.shapes.size()));
    for (const ObjectShape& sh : m.shapes) {
      w.put<int32_t>(sh.object_id);
      w.put<float>(sh.origin.x);
      w.put<float>(sh.origin.y);
      w.put<float>(sh.rbox.center.x);
      w.put<float>(sh.rbox.center.y);
      w.put<float>(sh.rbox.size.width);
      w.put<float>(sh.rbox.size.height);
      w.put<float>(sh.rbox.angle);
      w.put<uint32_t>(static_cast<uint32_t>(sh.outline.size()));
      for (const cv::Point2f& p : sh.outline) {
        w.put<float>(p.x);
        w.put<float>(p.y);
      }
      w.put<uint32_t>(static_cast<uint32_t>(sh.edges.size()));
      for (const EdgePoint& e : sh.edges) {
        w.put<float>(e.x);
        w.put<float>(e.y);
        w.put<float>(e.nx);
        w.put<float>(e.ny);
        w.put<uint8_t>(e.silhouette ? 1 : 0);
      }
    }
    w.put<uint32_t>(static_cast<uint32_t>(m.templates.size()));
    for (const Template& t : m.templates) w.put<int32_t>(t.shape_id);
    w.endChunk(c);
  }

  if (m.camera.valid) {
    c = w.beginChunk(kCamera, kChunkVersion);
    w.put<double>(m.camera.fx);
    w.put<double>(m.camera.fy);
    w.put<double>(m.camera.cx);
    w.put<double>(m.camera.cy);
    w.put<int32_t>(m.camera.width);
    w.put<int32_t>(m.camera.height);
    w.endChunk(c);
  }
  return std::move(w.bytes());
}

void parseShapes(Reader& r, Model& m) {
  const uint32_t n = r.get<uint32_t>();
  if (n > r.left() / 32) r.fail("shape count larger than the section");
  m.shapes.resize(n);
  for (ObjectShape& sh : m.shapes) {
    sh.object_id = r.get<int32_t>();
    sh.origin.x = r.get<float>();
    sh.origin.y = r.get<float>();
    sh.rbox.center.x = r.get<float>();
    sh.rbox.center.y = r.get<float>();
    sh.rbox.size.width = r.get<float>();
    sh.rbox.size.height = r.get<float>();
    sh.rbox.angle = r.get<float>();
    const uint32_t points = r.get<uint32_t>();
    if (points > r.left() / 8) r.fail("outline point count larger than the section");
    sh.outline.resize(points);
    for (cv::Point2f& p : sh.outline) {
      p.x = r.get<float>();
      p.y = r.get<float>();
    }
    const uint32_t edges = r.get<uint32_t>();
    if (edges > r.left() / 17) r.fail("edge point count larger than the section");
    sh.edges.resize(edges);
    for (EdgePoint& e : sh.edges) {
      e.x = r.get<float>();
      e.y = r.get<float>();
      e.nx = r.get<float>();
      e.ny = r.get<float>();
      const uint8_t flags = r.get<uint8_t>();
      if (flags > 1) r.fail("an edge point has unknown flags");
      e.silhouette = flags == 1;
    }
  }
  const uint32_t count = r.get<uint32_t>();
  if (count != m.templates.size())
    r.fail("it names the shapes of " + std::to_string(count) + " templates, the model has " +
           std::to_string(m.templates.size()));
  for (Template& t : m.templates) t.shape_id = r.get<int32_t>();
  if (r.left() != 0) r.fail("unexpected bytes at its end");
  if (const std::string e = validateShapes(m); !e.empty()) r.fail(e);
}

void parseCascades(Reader& r, Model& m) {
  const uint32_t n = r.get<uint32_t>();
  // Every cascade needs at least its object, two counts, a member and a stage.
  if (n > r.left() / 32) r.fail("cascade count larger than the section");
  m.cascades.resize(n);
  for (Cascade& k : m.cascades) {
    k.object_id = r.get<int32_t>();
    const uint32_t members = r.get<uint32_t>();
    if (members > r.left() / 4) r.fail("member count larger than the section");
    for (uint32_t i = 0; i < members; ++i) k.members.push_back(r.get<int32_t>());
    const uint32_t stages = r.get<uint32_t>();
    if (stages > r.left() / 16) r.fail("stage count larger than the section");
    for (uint32_t i = 0; i < stages; ++i) {
      CascadeStage st;
      st.template_id = r.get<int32_t>();
      st.tau = r.get<float>();
      st.alpha = r.get<float>();
      st.reject = r.get<float>();
      k.stages.push_back(st);
    }
  }
  if (r.left() != 0) r.fail("unexpected bytes at its end");
  if (const std::string e = validateCascades(m); !e.empty()) r.fail(e);
}

void parseParams(Reader& r, Params& p) {
  p.weak_threshold = r.get<float>();
  p.strong_threshold = r.get<float>();
  p.vote_min = r.get<int32_t>();
  p.blur_ksize = r.get<int32_t>();
  const uint32_t n = r.get<uint32_t>();
  if (n < 1 || n > static_cast<uint32_t>(kMaxLevels)) r.fail("bad pyramid level count " + std::to_string(n));
  p.T.resize(n);
  for (uint32_t i = 0; i < n; ++i) p.T[i] = r.get<int32_t>();
  const std::string err = p.validate();
  if (!err.empty()) r.fail(err);
}

void parseObjects(Reader& r, std::vector<ObjectInfo>& objects) {
  const uint32_t n = r.get<uint32_t>();
  if (n > r.left() / 8) r.fail("object count " + std::to_string(n) + " exceeds the data");
  objects.resize(n);
  for (ObjectInfo& o : objects) {
    o.name = r.str();
    o.source = r.str();
  }
}

void parseTemplates(Reader& r, Model& m) {
  const uint32_t n = r.get<uint32_t>();
  constexpr size_t kMinTemplateBytes = 4 * 8 + 1 + 12 * 8 + 2 * 4 + 4;
  if (n > r.left() / kMinTemplateBytes) r.fail("template count " + std::to_string(n) + " exceeds the data");
  m.templates.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    Template& t = m.templates[i];
    t.id = static_cast<int>(i);
    t.object_id = r.get<int32_t>();
    if (t.object_id < 0 || t.object_id >= static_cast<int>(m.objects.size()))
      r.fail("template " + std::to_string(i) + " names object " + std::to_string(t.object_id) +
             " of " + std::to_string(m.objects.size()));
    t.view_id = r.get<int32_t>();
    t.rotation = r.get<float>();
    t.scale = r.get<float>();
    t.box.x = r.get<int32_t>();
    t.box.y = r.get<int32_t>();
    t.box.width = r.get<int32_t>();
    t.box.height = r.get<int32_t>();
    t.pose.valid = r.get<uint8_t>() != 0;
    for (int k = 0; k < 9; ++k) t.pose.R.val[k] = r.get<double>();
    for (int k = 0; k < 3; ++k) t.pose.t[k] = r.get<double>();
    t.anchor.x = r.get<float>();
    t.anchor.y = r.get<float>();
    const uint32_t nl = r.get<uint32_t>();
    if (nl != m.params.T.size())
      r.fail("template " + std::to_string(i) + " has " + std::to_string(nl) + " levels, the model " +
             std::to_string(m.params.T.size()));
    t.levels.resize(nl);
    for (TemplateLevel& l : t.levels) {
      const uint8_t mod = r.get<uint8_t>();
      if (mod > static_cast<uint8_t>(Modality::DepthNormal)) r.fail("unknown modality " + std::to_string(mod));
      l.modality = static_cast<Modality>(mod);
      l.width = r.get<int32_t>();
      l.height = r.get<int32_t>();
      const uint32_t nf = r.get<uint32_t>();
      if (nf > r.left() / 5) r.fail("feature count " + std::to_string(nf) + " exceeds the data");
      if (l.width < 1 || l.height < 1 || l.width > 32767 || l.height > 32767)
        r.fail("template " + std::to_string(i) + " has a bad size");
      l.features.resize(nf);
      for (Feature& f : l.features) {
        f.x = r.get<int16_t>();
        f.y = r.get<int16_t>();
        f.label = r.get<uint8_t>();
        if (f.label >= kNumOrientations || f.x < 0 || f.y < 0 || f.x >= l.width || f.y >= l.height)
          r.fail("template " + std::to_string(i) + " has a feature out of range");
      }
    }
  }
}

void parseColors(Reader& r, Model& m) {
  const uint32_t with = r.get<uint32_t>();
  if (with > m.templates.size()) r.fail("more templates with colours than templates");
  for (uint32_t k = 0; k < with; ++k) {
    const uint32_t i = r.get<uint32_t>(), n = r.get<uint32_t>();
    if (i >= m.templates.size()) r.fail("colour samples for template " + std::to_string(i) + ", which does not exist");
    if (n == 0 || n > kMaxColorSamplesPerTemplate) r.fail("template " + std::to_string(i) + " has " + std::to_string(n) + " colour samples");
    r.need(static_cast<size_t>(n) * 5);
    auto& cs = m.templates[i].colors;
    cs.resize(n);
    for (ColorSample& s : cs) {
      s.x = r.get<int16_t>();
      s.y = r.get<int16_t>();
      s.color = r.get<uint8_t>();
      if (s.color == 0 || (s.color & (s.color - 1))) r.fail("template " + std::to_string(i) + " has a bad colour class");
    }
  }
}

std::string errnoText() { return std::strerror(errno); }

}  // namespace

std::vector<char> modelBytes(const Model& model, const std::string& name) {
  if (const std::string e = validateModel(model); !e.empty()) throw ModelError(name + ": not saved: " + e);
  std::vector<char> payload = serialize(model);
  const uint32_t crc = static_cast<uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(payload.data()), static_cast<uInt>(payload.size())));
  Writer header;
  for (char ch : kMagic) header.put<char>(ch);
  header.put<uint32_t>(kModelVersion);
  header.put<uint32_t>(kHeaderSize);
  header.put<uint64_t>(payload.size());
  header.put<uint32_t>(crc);
  header.put<uint32_t>(0);
  std::vector<char> out = std::move(header.bytes());
  out.insert(out.end(), payload.begin(), payload.end());
  return out;
}

void saveModel(const Model& model, const std::string& path) {
  const std::vector<char> bytes = modelBytes(model, path);
  try {
    writeFileAtomically(path, {&bytes});
  } catch (const std::runtime_error& e) {
    throw ModelError(e.what());
  }
}

Model loadModel(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) throw ModelError(path + ": cannot open: " + errnoText());
  if (!S_ISREG(st.st_mode)) throw ModelError(path + ": not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelError(path + ": cannot open: " + errnoText());
  std::vector<char> data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw ModelError(path + ": read failed");
  return parseModel(data.data(), data.size(), path);
}

Model parseModel(const char* bytes, size_t size, const std::string& path) {
  if (size < kHeaderSize) {
    if (size >= 8 && std::memcmp(bytes, kMagic, 8) != 0)
      throw ModelError(path + ": not a gst-dtt model (bad magic)");
    throw ModelError(path + ": truncated: " + std::to_string(size) + " bytes, the header alone is " +
                     std::to_string(kHeaderSize));
  }
  if (std::memcmp(bytes, kMagic, 8) != 0) throw ModelError(path + ": not a gst-dtt model (bad magic)");
  Reader h(bytes + 8, kHeaderSize - 8, path, "header");
  const uint32_t version = h.get<uint32_t>();
  const uint32_t header_size = h.get<uint32_t>();
  const uint64_t payload_size = h.get<uint64_t>();
  const uint32_t crc = h.get<uint32_t>();
  if (version == 0 || version > kModelVersion)
    throw ModelError(path + ": model format version " + std::to_string(version) +
                     " is not supported (this build reads up to " + std::to_string(kModelVersion) + ")");
  if (header_size != kHeaderSize) throw ModelError(path + ": corrupt header (bad header size)");
  if (payload_size != size - kHeaderSize) {
    if (payload_size > size - kHeaderSize)
      throw ModelError(path + ": truncated: expected " + std::to_string(payload_size + kHeaderSize) +
                       " bytes, found " + std::to_string(size));
    throw ModelError(path + ": corrupt: " + std::to_string(size - kHeaderSize - payload_size) +
                     " unexpected bytes after the payload");
  }
  const char* payload = bytes + kHeaderSize;
  const uint32_t actual = static_cast<uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(payload), static_cast<uInt>(payload_size)));
  if (actual != crc) throw ModelError(path + ": corrupt: checksum mismatch (the file was damaged)");

  Model m;
  bool have_params = false, have_objects = false, have_templates = false;
  std::set<uint32_t> seen;  // known chunks: a second one would silently replace the first
  Reader chunks(payload, payload_size, path, "chunk table");
  while (chunks.left() > 0) {
    const uint32_t tag = chunks.get<uint32_t>();
    const uint32_t chunk_version = chunks.get<uint32_t>();
    const uint64_t size = chunks.get<uint64_t>();
    if (size > chunks.left()) chunks.fail("chunk larger than the file");
    const bool known =
        tag == kParams || tag == kObjects || tag == kTemplates || tag == kColors || tag == kCamera || tag == kCascades ||
        tag == kCalibration || tag == kShapes;
    if (known && (chunk_version == 0 || chunk_version > kChunkVersion))
      throw ModelError(path + ": " + tagName(tag) + " chunk version " + std::to_string(chunk_version) +
                       " is not supported (this build reads up to " + std::to_string(kChunkVersion) +
                       "); the model was written by a newer gst-dtt");
    if (known && !seen.insert(tag).second)
      throw ModelError(path + ": corrupt: a second " + tagName(tag) + " chunk (each section may appear once)");
    const char* body = payload + (payload_size - chunks.left());
    if (tag == kParams) {
      Reader r(body, size, path, "parameters");
      parseParams(r, m.params);
      have_params = true;
    } else if (tag == kObjects) {
      Reader r(body, size, path, "objects");
      parseObjects(r, m.objects);
      have_objects = true;
    } else if (tag == kTemplates) {
      if (!have_params || !have_objects) chunks.fail("templates come before parameters or objects");
      Reader r(body, size, path, "templates");
      parseTemplates(r, m);
      have_templates = true;
    } else if (tag == kColors) {
      if (!have_templates) chunks.fail("colour samples come before the templates");
      Reader r(body, size, path, "colour samples");
      parseColors(r, m);
    } else if (tag == kCalibration) {
      if (!have_templates) chunks.fail("calibration comes before the templates");
      Reader r(body, size, path, "calibration");
      const uint32_t n = r.get<uint32_t>();
      if (n > r.left() / 8) r.fail("entry count larger than the section");
      m.calibration.resize(n);
      for (ScoreCalibration& k : m.calibration) {
        k.a = r.get<float>();
        k.b = r.get<float>();
      }
      if (r.left() != 0) r.fail("unexpected bytes at its end");
      if (const std::string e = validateCalibration(m); !e.empty()) r.fail(e);
    } else if (tag == kShapes) {
      if (!have_templates) chunks.fail("shapes come before the templates");
      Reader r(body, size, path, "shapes");
      parseShapes(r, m);
    } else if (tag == kCascades) {
      if (!have_templates) chunks.fail("cascades come before the templates");
      Reader r(body, size, path, "cascades");
      parseCascades(r, m);
    } else if (tag == kCamera) {
      Reader r(body, size, path, "camera");
      m.camera.fx = r.get<double>();
      m.camera.fy = r.get<double>();
      m.camera.cx = r.get<double>();
      m.camera.cy = r.get<double>();
      m.camera.width = r.get<int32_t>();
      m.camera.height = r.get<int32_t>();
      if (!(m.camera.fx > 0 && m.camera.fy > 0)) r.fail("focal lengths must be positive");
      m.camera.valid = true;
    }
    // Unknown chunks are skipped: they belong to newer writers.
    chunks.skip(size);
  }
  if (!have_params || !have_objects || !have_templates)
    throw ModelError(path + ": corrupt: a required section is missing");
  // Each chunk was checked on its own; now what they say of each other.
  if (const std::string e = validateModel(m); !e.empty()) throw ModelError(path + ": inconsistent model: " + e);
  return m;
}

}  // namespace dtt
