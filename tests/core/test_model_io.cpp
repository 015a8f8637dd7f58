// Model files: round trip, atomic writes, and clear errors for damaged files.
#include "dtt/matcher.hpp"
#include "dtt/model.hpp"
#include "model_bytes.hpp"
#include "dtt/train.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <thread>

namespace fs = std::filesystem;

namespace {

// A scratch folder per test, removed afterwards.
class ModelFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("dtt-model-test-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

using dtt::test::appendChunk;
using dtt::test::bytesOf;
using dtt::test::chunkAt;
using dtt::test::fixCrc;
using dtt::test::kCrcAt;
using dtt::test::kHeader;
using dtt::test::kVersionAt;
using dtt::test::readFile;
using dtt::test::writeFile;

dtt::Model sampleModel(int templates = 3, int features = 40) {
  dtt::Model m;
  m.params.weak_threshold = 12.5f;
  m.params.strong_threshold = 48.0f;
  m.params.vote_min = 4;
  m.params.blur_ksize = 3;
  m.params.T = {5, 8, 8};
  m.addObject("part", "images/part.png");
  m.addObject("pin \xc3\xa9", "");  // UTF-8 name, empty source
  m.camera = {true, 572.4114, 573.57043, 325.2611, 242.04899, 640, 480};
  std::mt19937 rng(17);
  for (int i = 0; i < templates; ++i) {
    dtt::Template t;
    t.object_id = i % 2;
    t.view_id = 1000 + i;
    t.rotation = -37.5f + i;
    t.scale = 0.75f + 0.01f * i;
    t.box = cv::Rect(3 + i, 4, 50 + i, 61);
    t.pose.valid = i % 2 == 0;
    for (int k = 0; k < 9; ++k) t.pose.R.val[k] = 0.1 * k - 0.33 * i;
    t.pose.t = cv::Vec3d(-12.25 + i, 7.5, 640.125);
    t.anchor = cv::Point2f(25.5f + i, 30.25f);
    for (int l = 0; l < 3; ++l) {
      dtt::TemplateLevel lev;
      lev.modality = l == 2 ? dtt::Modality::DepthNormal : dtt::Modality::Gradient;
      lev.width = 60 >> l;
      lev.height = 70 >> l;
      for (int f = 0; f < features; ++f)
        lev.features.push_back({static_cast<int16_t>(rng() % lev.width), static_cast<int16_t>(rng() % lev.height),
                                static_cast<uint8_t>(rng() % 8)});
      t.levels.push_back(lev);
    }
    if (i % 2 == 1)  // some templates carry colour samples, some none
      for (int k = 0; k < 5 + i % 7; ++k)
        t.colors.push_back({static_cast<int16_t>(t.box.x + k), static_cast<int16_t>(t.box.y + 3 * k), static_cast<uint8_t>(1u << (k % 8))});
    m.addTemplate(t);
  }
  return m;
}

void expectEqual(const dtt::Model& a, const dtt::Model& b) {
  EXPECT_EQ(a.params.weak_threshold, b.params.weak_threshold);
  EXPECT_EQ(a.params.strong_threshold, b.params.strong_threshold);
  EXPECT_EQ(a.params.vote_min, b.params.vote_min);
  EXPECT_EQ(a.params.blur_ksize, b.params.blur_ksize);
  EXPECT_EQ(a.params.T, b.params.T);
  ASSERT_EQ(a.objects.size(), b.objects.size());
  for (size_t i = 0; i < a.objects.size(); ++i) {
    EXPECT_EQ(a.objects[i].name, b.objects[i].name);
    EXPECT_EQ(a.objects[i].source, b.objects[i].source);
  }
  EXPECT_EQ(a.camera.valid, b.camera.valid);
  EXPECT_EQ(a.camera.fx, b.camera.fx);
  EXPECT_EQ(a.camera.fy, b.camera.fy);
  EXPECT_EQ(a.camera.cx, b.camera.cx);
  EXPECT_EQ(a.camera.cy, b.camera.cy);
  EXPECT_EQ(a.camera.width, b.camera.width);
  EXPECT_EQ(a.camera.height, b.camera.height);
  ASSERT_EQ(a.templates.size(), b.templates.size());
  for (size_t i = 0; i < a.templates.size(); ++i) {
    const auto &s = a.templates[i], &t = b.templates[i];
    SCOPED_TRACE("template " + std::to_string(i));
    EXPECT_EQ(s.id, t.id);
    EXPECT_EQ(s.object_id, t.object_id);
    EXPECT_EQ(s.view_id, t.view_id);
    EXPECT_EQ(s.rotation, t.rotation);
    EXPECT_EQ(s.scale, t.scale);
    EXPECT_EQ(s.box, t.box);
    EXPECT_EQ(s.pose.valid, t.pose.valid);
    for (int k = 0; k < 9; ++k) EXPECT_EQ(s.pose.R.val[k], t.pose.R.val[k]);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(s.pose.t[k], t.pose.t[k]);
    EXPECT_EQ(s.anchor, t.anchor);
    ASSERT_EQ(s.colors.size(), t.colors.size());
    for (size_t k = 0; k < s.colors.size(); ++k) {
      EXPECT_EQ(s.colors[k].x, t.colors[k].x);
      EXPECT_EQ(s.colors[k].y, t.colors[k].y);
      EXPECT_EQ(s.colors[k].color, t.colors[k].color);
    }
    ASSERT_EQ(s.levels.size(), t.levels.size());
    for (size_t l = 0; l < s.levels.size(); ++l) {
      EXPECT_EQ(s.levels[l].modality, t.levels[l].modality);
      EXPECT_EQ(s.levels[l].width, t.levels[l].width);
      EXPECT_EQ(s.levels[l].height, t.levels[l].height);
      ASSERT_EQ(s.levels[l].features.size(), t.levels[l].features.size());
      for (size_t f = 0; f < s.levels[l].features.size(); ++f) {
        EXPECT_EQ(s.levels[l].features[f].x, t.levels[l].features[f].x);
        EXPECT_EQ(s.levels[l].features[f].y, t.levels[l].features[f].y);
        EXPECT_EQ(s.levels[l].features[f].label, t.levels[l].features[f].label);
      }
    }
  }
}

// Loads `p` expecting a ModelError whose message names the file and contains `what`.
void expectLoadError(const std::string& p, const std::string& what, const std::string& context) {
  try {
    dtt::loadModel(p);
    ADD_FAILURE() << context << ": loaded without error";
  } catch (const dtt::ModelError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(p), std::string::npos) << context << ": message does not name the file: " << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << context << ": expected '" << what << "' in: " << msg;
  } catch (const std::exception& e) {
    ADD_FAILURE() << context << ": threw a non-ModelError: " << e.what();
  }
}

TEST_F(ModelFile, RoundTripKeepsEveryField) {
  const dtt::Model m = sampleModel();
  const std::string p = path("m.dtt");
  dtt::saveModel(m, p);
  expectEqual(m, dtt::loadModel(p));
  // Without a camera the camera stays invalid.
  dtt::Model nocam = sampleModel(2);
  nocam.camera = dtt::Camera();
  dtt::saveModel(nocam, p);
  const dtt::Model back = dtt::loadModel(p);
  EXPECT_FALSE(back.camera.valid);
  expectEqual(nocam, back);
  // An empty model (no objects, no templates) also survives.
  dtt::Model empty;
  dtt::saveModel(empty, p);
  expectEqual(empty, dtt::loadModel(p));
}

TEST_F(ModelFile, SaveLeavesNoTemporaryFile) {
  dtt::saveModel(sampleModel(), path("a.dtt"));
  dtt::saveModel(sampleModel(5), path("a.dtt"));  // overwrite
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename().string());
  ASSERT_EQ(names.size(), 1u) << "left over: " << (names.size() > 1 ? names[1] : "");
  EXPECT_EQ(names[0], "a.dtt");
  EXPECT_EQ(dtt::loadModel(path("a.dtt")).templates.size(), 5u);
}

// The temporary files in the model's folder.
std::vector<std::string> temporaries(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".tmp.") != std::string::npos) out.push_back(e.path().filename().string());
  return out;
}

// A writer killed inside the save window leaves "<model>.tmp.<pid>.<n>"; the next save removes
// the files of writers that are gone, and keeps those of live ones.
TEST_F(ModelFile, TheNextSaveRemovesTemporariesOfDeadWriters) {
  const std::string p = path("m.dtt");
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) _exit(0);
  ASSERT_EQ(waitpid(child, nullptr, 0), child);
  writeFile(p + ".tmp." + std::to_string(child) + ".123", {'x'});   // dead writer
  writeFile(p + ".tmp." + std::to_string(getppid()) + ".7", {'y'});  // a live process
  writeFile(path("other.dtt.tmp." + std::to_string(child) + ".5"), {'z'});  // another file's
  writeFile(p + ".tmp.abc.1", {'w'});  // not a writer's name
  dtt::saveModel(sampleModel(2), p);
  auto left = temporaries(dir_);
  std::sort(left.begin(), left.end());
  EXPECT_EQ(left, (std::vector<std::string>{"m.dtt.tmp." + std::to_string(getppid()) + ".7", "m.dtt.tmp.abc.1",
                                             "other.dtt.tmp." + std::to_string(child) + ".5"}));
  EXPECT_EQ(dtt::loadModel(p).templates.size(), 2u);
}

// kill -9 at random moments of a save loop in a child: the model always loads, with the old or the
// new content, and the next save leaves no temporary file.
TEST_F(ModelFile, KillsDuringSavesNeverTearTheModel) {
  const std::string p = path("m.dtt");
  const dtt::Model a = sampleModel(2000, 63), b = sampleModel(2001, 63);
  // Kill moments spread over a few saves, however fast this build saves (ASan's is ten times slower).
  const auto t0 = std::chrono::steady_clock::now();
  dtt::saveModel(a, p);
  const long save_us = std::max<long>(
      1000, std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0).count());
  std::mt19937 rng(7);
  int left_behind = 0;
  // 50 kills, and more until one has landed inside the window (slow builds such as ASan's spend
  // most of a save serializing, before the temporary file exists).
  for (int kill_no = 0; kill_no < 50 || (left_behind == 0 && kill_no < 400); ++kill_no) {
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      for (int i = 0;; ++i) {
        try {
          dtt::saveModel(i % 2 ? a : b, p);
        } catch (...) {
          _exit(3);
        }
      }
    }
    std::this_thread::sleep_for(std::chrono::microseconds(save_us / 2 + rng() % (4 * save_us)));
    ASSERT_EQ(kill(child, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the saving child stopped by itself, status " << status;
    size_t n = 0;
    ASSERT_NO_THROW(n = dtt::loadModel(p).templates.size()) << "kill " << kill_no;
    EXPECT_TRUE(n == 2000 || n == 2001) << n;
    left_behind += !temporaries(dir_).empty();
    dtt::saveModel(kill_no % 2 ? a : b, p);
    EXPECT_EQ(temporaries(dir_), std::vector<std::string>{}) << "after kill " << kill_no;
  }
  // The kills must land inside the window at least sometimes, or this test shows nothing.
  EXPECT_GT(left_behind, 0);
  std::printf("kills during saves: %d left a temporary file, removed by the next save\n", left_behind);
}

TEST_F(ModelFile, SaveToAMissingFolderNamesThePath) {
  const std::string p = path("no/such/folder/m.dtt");
  try {
    dtt::saveModel(sampleModel(), p);
    FAIL() << "saved into a missing folder";
  } catch (const dtt::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

// A write that fails half way (file size limit) must leave the old file intact and no temp file.
TEST_F(ModelFile, FailedSaveLeavesTheExistingFileIntact) {
  const std::string p = path("keep.dtt");
  dtt::saveModel(sampleModel(2), p);
  const auto before = readFile(p);
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 4096;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  bool threw = false;
  std::string msg;
  try {
    dtt::saveModel(sampleModel(200, 60), p);  // far over 4 KiB
  } catch (const dtt::ModelError& e) {
    threw = true;
    msg = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_TRUE(threw) << "a write over the file size limit did not fail";
  EXPECT_NE(msg.find(p), std::string::npos) << msg;
  EXPECT_EQ(readFile(p), before) << "the existing model was changed";
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir_)) files += e.is_regular_file();
  EXPECT_EQ(files, 1) << "a temporary file was left behind";
  expectEqual(sampleModel(2), dtt::loadModel(p));
}

TEST_F(ModelFile, MissingFileAndFolderAreErrors) {
  expectLoadError(path("absent.dtt"), "cannot open", "missing file");
  try {
    dtt::loadModel(dir_.string());
    ADD_FAILURE() << "loaded a folder";
  } catch (const dtt::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find(dir_.string()), std::string::npos) << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "non-ModelError for a folder: " << e.what();
  }
}

TEST_F(ModelFile, TruncatedFilesSayTruncated) {
  const std::string good = path("good.dtt");
  dtt::saveModel(sampleModel(), good);
  const auto data = readFile(good);
  ASSERT_GT(data.size(), 200u);
  for (size_t len : {size_t(0), size_t(7), size_t(8), size_t(31), size_t(32), size_t(33), data.size() / 2,
                     data.size() - 1}) {
    const std::string p = path("cut.dtt");
    writeFile(p, std::vector<char>(data.begin(), data.begin() + static_cast<long>(len)));
    expectLoadError(p, "truncated", "cut at " + std::to_string(len));
  }
  // Every length: never a crash, always a ModelError.
  for (size_t len = 0; len < data.size(); len += 13) {
    const std::string p = path("cut.dtt");
    writeFile(p, std::vector<char>(data.begin(), data.begin() + static_cast<long>(len)));
    EXPECT_THROW(dtt::loadModel(p), dtt::ModelError) << "cut at " << len;
  }
}

TEST_F(ModelFile, BitFlipsInThePayloadFailTheChecksum) {
  const std::string good = path("good.dtt");
  dtt::saveModel(sampleModel(), good);
  const auto data = readFile(good);
  std::mt19937 rng(5);
  for (int i = 0; i < 40; ++i) {
    auto d = data;
    const size_t at = kHeader + rng() % (d.size() - kHeader);
    d[at] = static_cast<char>(d[at] ^ (1 << (rng() % 8)));
    const std::string p = path("flip.dtt");
    writeFile(p, d);
    expectLoadError(p, "checksum", "bit flip at byte " + std::to_string(at));
  }
  // A damaged checksum field itself.
  auto d = data;
  d[kCrcAt] = static_cast<char>(d[kCrcAt] ^ 0x40);
  writeFile(path("crc.dtt"), d);
  expectLoadError(path("crc.dtt"), "checksum", "crc field");
}

TEST_F(ModelFile, WrongMagicAndFutureVersion) {
  const std::string good = path("good.dtt");
  dtt::saveModel(sampleModel(), good);
  const auto data = readFile(good);
  auto d = data;
  d[0] = 'X';
  writeFile(path("magic.dtt"), d);
  expectLoadError(path("magic.dtt"), "magic", "wrong magic");
  // A PNG is not a model, however long.
  writeFile(path("png.dtt"), {'\x89', 'P', 'N', 'G', '\r', '\n', '\x1a', '\n', 0, 0, 0, 13});
  expectLoadError(path("png.dtt"), "magic", "png signature");
  d = data;
  const uint32_t future = dtt::kModelVersion + 1;
  std::memcpy(d.data() + kVersionAt, &future, 4);
  writeFile(path("future.dtt"), d);
  expectLoadError(path("future.dtt"), "version", "future version");
  const uint32_t zero = 0;
  std::memcpy(d.data() + kVersionAt, &zero, 4);
  writeFile(path("zero.dtt"), d);
  expectLoadError(path("zero.dtt"), "version", "version 0");
  // Extra bytes after the payload.
  d = data;
  d.push_back('x');
  writeFile(path("long.dtt"), d);
  EXPECT_THROW(dtt::loadModel(path("long.dtt")), dtt::ModelError);
}

// Each chunk is tag u32, version u32, size u64, body. A known chunk at a newer version than this
// build reads is refused with its name; an unknown chunk at any version is skipped.
TEST_F(ModelFile, NewerChunkVersionsAreRefusedByName) {
  const std::string good = path("good.dtt");
  dtt::saveModel(sampleModel(), good);
  const auto data = readFile(good);
  int chunks = 0;
  for (size_t at = kHeader; at + 16 <= data.size(); ++chunks) {
    const std::string tag(data.data() + at, 4);
    uint64_t size = 0;
    std::memcpy(&size, data.data() + at + 8, 8);
    auto d = data;
    const uint32_t newer = 2;
    std::memcpy(d.data() + at + 4, &newer, 4);
    fixCrc(d);
    writeFile(path("newer.dtt"), d);
    expectLoadError(path("newer.dtt"), tag + " chunk version 2", "chunk " + tag);
    at += 16 + size;
  }
  EXPECT_EQ(chunks, 5);  // PARM OBJS TMPL COLR CAMR
  // An unknown chunk appended at version 9 is skipped.
  auto d = data;
  const char extra[16] = {'X', 'T', 'R', 'A', 9, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  d.insert(d.end(), extra, extra + 16);
  const uint64_t payload = d.size() - kHeader;
  std::memcpy(d.data() + 16, &payload, 8);
  fixCrc(d);
  writeFile(path("extra.dtt"), d);
  EXPECT_EQ(dtt::loadModel(path("extra.dtt")).templates.size(), 3u);
}

// Offset of the first feature's label in the single template of sampleModel(1, F): found by
// saving a model whose only difference is that label, so the test does not hard-code the layout.
size_t firstLabelOffset(const std::string& dir) {
  dtt::Model a = sampleModel(1), b = a;
  a.templates[0].levels[0].features[0].label = 1;
  b.templates[0].levels[0].features[0].label = 6;
  dtt::saveModel(a, dir + "/la.dtt");
  dtt::saveModel(b, dir + "/lb.dtt");
  const auto da = readFile(dir + "/la.dtt"), db = readFile(dir + "/lb.dtt");
  fs::remove(dir + "/la.dtt");
  fs::remove(dir + "/lb.dtt");
  size_t diff = 0, at = 0;
  for (size_t i = kHeader; i < da.size(); ++i)
    if (da[i] != db[i]) { ++diff; at = i; }
  EXPECT_EQ(diff, 1u);
  return at;
}

TEST_F(ModelFile, BadContentWithAValidChecksumIsRejected) {
  const size_t at = firstLabelOffset(dir_.string());
  dtt::Model m = sampleModel(1);
  m.templates[0].levels[0].features[0].label = 1;
  dtt::saveModel(m, path("x.dtt"));
  auto d = readFile(path("x.dtt"));
  ASSERT_EQ(d[at], 1);
  d[at] = 9;  // no such orientation
  fixCrc(d);
  writeFile(path("label.dtt"), d);
  expectLoadError(path("label.dtt"), "feature", "feature label 9");
  // Huge counts in an otherwise valid file: rejected, not allocated.
  for (size_t off = kHeader; off + 4 <= d.size(); off += 97) {
    auto e = readFile(path("x.dtt"));
    const uint32_t huge = 0x7fffffff;
    std::memcpy(e.data() + off, &huge, 4);
    fixCrc(e);
    writeFile(path("huge.dtt"), e);
    try {
      dtt::loadModel(path("huge.dtt"));  // some offsets hit plain values (a rotation): fine
    } catch (const dtt::ModelError&) {
    } catch (const std::exception& ex) {
      ADD_FAILURE() << "count at " << off << ": non-ModelError " << ex.what();
    }
  }
}

// The colour samples' chunk is checked like the others (here it ends the file: no camera).
TEST_F(ModelFile, BadColourSamplesAreRejected) {
  dtt::Model m = sampleModel(2);
  m.camera = dtt::Camera();
  dtt::saveModel(m, path("c.dtt"));
  auto d = readFile(path("c.dtt"));
  ASSERT_EQ(static_cast<uint8_t>(d.back()), m.templates[1].colors.back().color);
  d.back() = 3;  // two classes in one sample
  fixCrc(d);
  writeFile(path("class.dtt"), d);
  expectLoadError(path("class.dtt"), "colour class", "two-bit colour class");
}

// A section may appear once: a second OBJS or PARM after the templates used to replace the first
// silently (an emptied object list, labels "?"; 4 levels against templates of 2, no detections).
TEST_F(ModelFile, RepeatedChunksAreRefusedByName) {
  dtt::saveModel(sampleModel(3), path("r.dtt"));
  const auto good = readFile(path("r.dtt"));
  auto objs = good;
  appendChunk(objs, "OBJS", bytesOf(uint32_t{0}));
  writeFile(path("objs.dtt"), objs);
  expectLoadError(path("objs.dtt"), "second OBJS chunk", "emptied objects after TMPL");
  auto parm = good;
  appendChunk(parm, "PARM", bytesOf(50.f, 60.f, int32_t{4}, int32_t{5}, uint32_t{4}, int32_t{4}, int32_t{8}, int32_t{8},
                                    int32_t{8}));
  writeFile(path("parm.dtt"), parm);
  expectLoadError(path("parm.dtt"), "second PARM chunk", "4 levels after TMPL");
  auto tmpl = good;
  const size_t at = chunkAt(tmpl, "TMPL");
  ASSERT_GT(at, 0u);
  uint64_t size = 0;
  std::memcpy(&size, tmpl.data() + at + 8, 8);
  appendChunk(tmpl, "TMPL", std::vector<char>(tmpl.begin() + at + 16, tmpl.begin() + at + 16 + size));
  writeFile(path("tmpl.dtt"), tmpl);
  expectLoadError(path("tmpl.dtt"), "second TMPL chunk", "templates twice");
  // Unknown chunks belong to newer writers and may repeat.
  auto unknown = good;
  appendChunk(unknown, "XTRA", bytesOf(uint32_t{1}));
  appendChunk(unknown, "XTRA", bytesOf(uint32_t{2}));
  writeFile(path("unknown.dtt"), unknown);
  EXPECT_EQ(dtt::loadModel(path("unknown.dtt")).templates.size(), 3u);
}

// Each cross-reference between parts, checked once all chunks are read; saveModel refuses the same
// models, so that no writer makes a file the reader refuses.
TEST_F(ModelFile, ContradictoryModelsAreRefused) {
  struct Case {
    const char* what;
    std::function<void(dtt::Model&)> damage;
  };
  const std::vector<Case> cases = {
      {"the parameters 4", [](dtt::Model& m) { m.params.T = {4, 8, 8, 8}; }},
      {"names object 1 of 1", [](dtt::Model& m) { m.objects.pop_back(); }},
      {"has no name", [](dtt::Model& m) { m.objects[0].name.clear(); }},
      {"feature outside the template", [](dtt::Model& m) { m.templates[2].levels[1].features[0].x = 30; }},
      {"colour sample lies outside", [](dtt::Model& m) { m.templates[1].colors[0].y = -1; }},
      {"colour class", [](dtt::Model& m) { m.templates[1].colors[0].color = 0; }},
      {"its id is", [](dtt::Model& m) { m.templates[2].id = 0; }},
      // Found by fuzz-model-payload: a box this far out overflowed the colour-sample test.
      {"object box is out of range", [](dtt::Model& m) { m.templates[1].box = cv::Rect(-1327497216, 0, 10, 10); }},
      {"object box is out of range", [](dtt::Model& m) { m.templates[0].box.width = -1; }},
  };
  for (const Case& c : cases) {
    dtt::Model m = sampleModel(3);
    c.damage(m);
    EXPECT_NE(dtt::validateModel(m).find(c.what), std::string::npos) << c.what << ": " << dtt::validateModel(m);
    try {
      dtt::saveModel(m, path("bad.dtt"));
      ADD_FAILURE() << c.what << ": saved";
    } catch (const dtt::ModelError& e) {
      EXPECT_NE(std::string(e.what()).find("not saved"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(path("bad.dtt"))) << c.what;
  }
  EXPECT_EQ(dtt::validateModel(sampleModel(3)), "");
  // A colour sample moved outside its box inside an otherwise valid file (the last bytes of COLR
  // are the last sample's x, y, class when there is no camera).
  dtt::Model m = sampleModel(2);
  m.camera = dtt::Camera();
  dtt::saveModel(m, path("c.dtt"));
  auto d = readFile(path("c.dtt"));
  const int16_t far = 30000;
  std::memcpy(d.data() + d.size() - 5, &far, 2);
  fixCrc(d);
  writeFile(path("far.dtt"), d);
  expectLoadError(path("far.dtt"), "inconsistent model: template 1: a colour sample lies outside", "sample at x=30000");
}

// The in-memory reader and writer are the file's.
TEST_F(ModelFile, BytesInMemoryAreTheFile) {
  const dtt::Model m = sampleModel(4);
  dtt::saveModel(m, path("mem.dtt"));
  const std::vector<char> bytes = dtt::modelBytes(m);
  EXPECT_EQ(bytes, readFile(path("mem.dtt")));
  expectEqual(m, dtt::parseModel(bytes.data(), bytes.size(), "in memory"));
  try {
    dtt::parseModel(bytes.data(), bytes.size() - 1, "in memory");
    ADD_FAILURE() << "truncated bytes parsed";
  } catch (const dtt::ModelError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("in memory: truncated", 0), 0u) << e.what();
  }
}

TEST_F(ModelFile, ThirtyThousandTemplatesLoad) {
  // Two levels, as the default parameters give.
  dtt::Model m = sampleModel(30000, 63);
  m.params.T = {4, 8};
  for (auto& t : m.templates) t.levels.pop_back();
  const std::string p = path("big.dtt");
  auto t0 = std::chrono::steady_clock::now();
  dtt::saveModel(m, p);
  const double save_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  t0 = std::chrono::steady_clock::now();
  const dtt::Model back = dtt::loadModel(p);
  const double load_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("30000 templates x 2 levels x 63 features: %.1f MB, save %.0f ms, load %.0f ms\n",
              fs::file_size(p) / 1e6, save_ms, load_ms);
  ASSERT_EQ(back.templates.size(), 30000u);
  EXPECT_EQ(back.templates.back().view_id, m.templates.back().view_id);
  EXPECT_EQ(back.templates.back().levels[1].features.back().label, m.templates.back().levels[1].features.back().label);
}

// ---- Shapes (SHAP chunk): the image-learnt parts' shapes and every template's shape index ----

const std::string kPin = std::string(DTT_SOURCE_ROOT) + "/examples/data/pin/train.png";

// The bundled pin learnt on a coarse grid (one shape), once; a second object from the same
// picture on another grid gives a second shape. Empty when the picture is missing.
const dtt::Model& pinModel() {
  static const dtt::Model m = [] {
    dtt::Model model;
    const cv::Mat image = cv::imread(kPin, cv::IMREAD_COLOR);
    if (image.empty()) return model;
    const cv::Mat mask = dtt::autoMask(image);
    dtt::TrainOptions to;
    to.rotations = {0, 345, 15};
    to.scales = {0.9f, 1.1f, 0.1f};
    dtt::trainFromImage(model, model.addObject("pin", kPin), image, mask, to);
    to.rotations = {0, 330, 30};
    to.scales = {1, 1, 1};
    dtt::trainFromImage(model, model.addObject("pin2", kPin), image, mask, to);
    return model;
  }();
  return m;
}

uint64_t chunkSize(const std::vector<char>& d, size_t at) {
  uint64_t size = 0;
  std::memcpy(&size, d.data() + at + 8, 8);
  return size;
}

class ShapeFile : public ModelFile {
 protected:
  void SetUp() override {
    ModelFile::SetUp();
    ASSERT_FALSE(pinModel().templates.empty()) << "cannot read " << kPin << ": the bundled training picture is missing";
  }
};

TEST_F(ShapeFile, ShapesRoundTrip) {
  const dtt::Model& m = pinModel();
  ASSERT_EQ(m.shapes.size(), 2u) << "one shape per trainFromImage call";
  EXPECT_EQ(m.shapes[0].object_id, 0);
  EXPECT_EQ(m.shapes[1].object_id, 1);
  for (const dtt::Template& t : m.templates) EXPECT_EQ(t.shape_id, t.object_id) << "template " << t.id;
  ASSERT_GT(m.shapes[0].edges.size(), 50u);
  ASSERT_GT(m.shapes[0].outline.size(), 8u);
  EXPECT_EQ(dtt::validateShapes(m), "");
  const std::string p = path("pin.dtt");
  dtt::saveModel(m, p);
  const dtt::Model back = dtt::loadModel(p);
  expectEqual(m, back);
  ASSERT_EQ(back.shapes.size(), m.shapes.size());
  for (size_t i = 0; i < m.shapes.size(); ++i) {
    SCOPED_TRACE("shape " + std::to_string(i));
    const dtt::ObjectShape &a = m.shapes[i], &b = back.shapes[i];
    EXPECT_EQ(a.object_id, b.object_id);
    EXPECT_EQ(a.origin, b.origin);
    EXPECT_EQ(a.rbox.center, b.rbox.center);
    EXPECT_EQ(a.rbox.size, b.rbox.size);
    EXPECT_EQ(a.rbox.angle, b.rbox.angle);
    ASSERT_EQ(a.outline.size(), b.outline.size());
    EXPECT_EQ(a.outline.front(), b.outline.front());
    EXPECT_EQ(a.outline.back(), b.outline.back());
    EXPECT_EQ(a.outline, b.outline);
    ASSERT_EQ(a.edges.size(), b.edges.size());
    for (size_t k = 0; k < a.edges.size(); ++k) {
      EXPECT_EQ(a.edges[k].x, b.edges[k].x) << k;
      EXPECT_EQ(a.edges[k].y, b.edges[k].y) << k;
      EXPECT_EQ(a.edges[k].nx, b.edges[k].nx) << k;
      EXPECT_EQ(a.edges[k].ny, b.edges[k].ny) << k;
    }
  }
  for (size_t i = 0; i < m.templates.size(); ++i) EXPECT_EQ(back.templates[i].shape_id, m.templates[i].shape_id) << i;
  // A model without shapes writes no SHAP chunk, and a template may lack a shape in one with them.
  EXPECT_EQ(chunkAt(readFile(p), "SHAP") > 0, true);
  dtt::saveModel(sampleModel(), path("plain.dtt"));
  EXPECT_EQ(chunkAt(readFile(path("plain.dtt")), "SHAP"), 0u);
  EXPECT_TRUE(dtt::loadModel(path("plain.dtt")).shapes.empty());
  dtt::Model some = m;
  some.templates[1].shape_id = -1;
  dtt::saveModel(some, p);
  EXPECT_EQ(dtt::loadModel(p).templates[1].shape_id, -1);
}

// saveModel refuses shapes that do not fit the model, naming what is wrong, and writes nothing.
TEST_F(ShapeFile, InconsistentShapesAreNotSaved) {
  const dtt::Model& good = pinModel();
  struct Case {
    const char* what;       // in the message
    void (*spoil)(dtt::Model&);
  };
  const Case cases[] = {
      {"names shape 2", [](dtt::Model& m) { m.templates[3].shape_id = 2; }},  // past the two shapes
      {"names shape -2", [](dtt::Model& m) { m.templates[0].shape_id = -2; }},
      {"names object 5", [](dtt::Model& m) { m.shapes[1].object_id = 5; }},  // a missing object
      {"names object -1", [](dtt::Model& m) { m.shapes[0].object_id = -1; }},
      {"is of object 0 but its shape 1", [](dtt::Model& m) { m.templates[0].shape_id = 1; }},
      {"not a unit vector", [](dtt::Model& m) { m.shapes[0].edges[7].nx = 2.0f; }},
      {"not a unit vector", [](dtt::Model& m) { m.shapes[1].edges.back().ny = std::nanf(""); }},
      {"outline of 2 points", [](dtt::Model& m) { m.shapes[0].outline.resize(2); }},
      {"non-finite outline point", [](dtt::Model& m) { m.shapes[0].outline[1].x = INFINITY; }},
      {"rotated box", [](dtt::Model& m) { m.shapes[1].rbox.size.width = -3; }},
      {"rotated box", [](dtt::Model& m) { m.shapes[0].origin.y = std::nanf(""); }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    dtt::Model m = good;
    c.spoil(m);
    EXPECT_NE(dtt::validateShapes(m), "");
    const std::string p = path("bad.dtt");
    try {
      dtt::saveModel(m, p);
      ADD_FAILURE() << "saved";
    } catch (const dtt::ModelError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(p), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.what), std::string::npos) << msg;
    }
    EXPECT_FALSE(fs::exists(p)) << "a refused model left a file";
  }
}

// The SHAP chunk is checked on load like the others: a file whose chunk does not fit its model is
// refused with a message naming the shapes section.
TEST_F(ShapeFile, ACorruptShapesChunkIsRefused) {
  const dtt::Model& m = pinModel();
  const std::string good = path("good.dtt");
  dtt::saveModel(m, good);
  const auto data = readFile(good);
  const size_t at = chunkAt(data, "SHAP");
  ASSERT_GT(at, 0u);
  const size_t end = at + 16 + chunkSize(data, at);
  const size_t T = m.templates.size();
  // The body ends with the template count and one int32 shape index per template.
  const size_t count_at = end - 4 * T - 4;
  uint32_t count = 0;
  std::memcpy(&count, data.data() + count_at, 4);
  ASSERT_EQ(count, T) << "layout: the template count before the shape indices";
  auto patched = [&](size_t off, auto value) {
    auto d = data;
    std::memcpy(d.data() + off, &value, sizeof(value));
    fixCrc(d);
    return d;
  };
  const std::string p = path("bad.dtt");
  writeFile(p, patched(count_at, static_cast<uint32_t>(T + 1)));
  expectLoadError(p, "shapes section", "template count + 1");
  writeFile(p, patched(count_at, static_cast<uint32_t>(T - 1)));
  expectLoadError(p, "shapes section", "template count - 1");
  // A template's index past the shapes, or onto the other object's shape.
  writeFile(p, patched(end - 4, static_cast<int32_t>(2)));
  expectLoadError(p, "shapes section", "shape index 2");
  writeFile(p, patched(end - 4, static_cast<int32_t>(0)));  // the last template is of object 1
  expectLoadError(p, "shapes section", "shape of another object");
  // The first shape's object, and its first edge point's normal.
  const size_t body = at + 16;
  writeFile(p, patched(body + 4, static_cast<int32_t>(9)));
  expectLoadError(p, "shapes section", "shape of object 9");
  const size_t outline_n_at = body + 4 + 4 + 8 + 20;
  uint32_t outline_n = 0;
  std::memcpy(&outline_n, data.data() + outline_n_at, 4);
  ASSERT_EQ(outline_n, m.shapes[0].outline.size()) << "layout: object, origin, rotated box, outline";
  const size_t edge0 = outline_n_at + 4 + 8 * outline_n + 4;
  float nx = 0;
  std::memcpy(&nx, data.data() + edge0 + 8, 4);
  ASSERT_EQ(nx, m.shapes[0].edges[0].nx) << "layout: the edge count, then x y nx ny";
  writeFile(p, patched(edge0 + 8, 3.0f));
  expectLoadError(p, "shapes section", "non-unit normal");
  // Huge counts are refused, not allocated.
  writeFile(p, patched(body, static_cast<uint32_t>(0x7fffffff)));
  expectLoadError(p, "shapes section", "huge shape count");
  writeFile(p, patched(outline_n_at, static_cast<uint32_t>(0x7fffffff)));
  expectLoadError(p, "shapes section", "huge outline count");
  // A newer SHAP chunk is refused by name.
  writeFile(p, patched(at + 4, static_cast<uint32_t>(2)));
  expectLoadError(p, "SHAP chunk version 2", "SHAP version 2");
  // Every byte of the chunk flipped in turn (checksum fixed): a ModelError or a model that still
  // validates, never a crash or another exception.
  for (size_t off = at + 16; off < end; off += 7) {
    auto d = data;
    d[off] = static_cast<char>(d[off] ^ 0x5a);
    fixCrc(d);
    writeFile(p, d);
    try {
      const dtt::Model back = dtt::loadModel(p);
      EXPECT_EQ(dtt::validateShapes(back), "") << "byte " << off;
    } catch (const dtt::ModelError&) {
    } catch (const std::exception& e) {
      ADD_FAILURE() << "byte " << off << ": non-ModelError " << e.what();
    }
  }
}

// A reader that predates shapes sees an unknown chunk (the tag renamed here) and skips it: no
// shapes, no template names one, and the model matches as before, only unplaced.
TEST_F(ShapeFile, OlderReadersSkipTheShapes) {
  const dtt::Model& m = pinModel();
  const std::string p = path("pin.dtt");
  dtt::saveModel(m, p);
  auto d = readFile(p);
  const size_t at = chunkAt(d, "SHAP");
  ASSERT_GT(at, 0u);
  std::memcpy(d.data() + at, "ZZZZ", 4);
  fixCrc(d);
  writeFile(p, d);
  const dtt::Model old = dtt::loadModel(p);
  EXPECT_TRUE(old.shapes.empty());
  ASSERT_EQ(old.templates.size(), m.templates.size());
  for (const dtt::Template& t : old.templates) EXPECT_EQ(t.shape_id, -1) << t.id;
  const cv::Mat frame = cv::imread(kPin, cv::IMREAD_COLOR);
  ASSERT_FALSE(frame.empty());
  dtt::MatchOptions mo;
  const auto with = dtt::Matcher(std::make_shared<dtt::Model>(m)).detect(frame, mo);
  const auto without = dtt::Matcher(std::make_shared<dtt::Model>(old)).detect(frame, mo);
  ASSERT_FALSE(with.empty());
  ASSERT_EQ(with.size(), without.size());
  EXPECT_GT(without.front().score, 90.0f);
  EXPECT_EQ(without.front().template_id, with.front().template_id);
  EXPECT_EQ(without.front().x, with.front().x);
  EXPECT_EQ(without.front().y, with.front().y);
  EXPECT_EQ(without.front().score, with.front().score);
  EXPECT_TRUE(with.front().placed);
  EXPECT_FALSE(without.front().placed);
}

}  // namespace
