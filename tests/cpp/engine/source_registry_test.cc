// A source scheme registered at run time opens through Session like the built-in ones: the
// registry (source/source_registry.h) is the only place that knows the schemes, not session.cc.
#include "irmocap/source/source_registry.h"

#include <gtest/gtest.h>

#include <cstring>

#include "irmocap/engine/session.h"
#include "irmocap/engine/source_schemes.h"
#include "irmocap/util/build_features.h"
#include "irmocap/util/check.h"
#include "test_scenes.h"

namespace irmocap {
namespace {

using namespace std::chrono_literals;

// `frames` sets of a uniform grey image per camera of a 2-camera thesis rig, 1 ms apart.
class CountingSource : public FrameSource {
 public:
  CountingSource(uint64_t frames, SourceOptions options) : FrameSource(options), frames_(frames) {}
  ~CountingSource() override { Close(); }
  double NominalFps() const override { return 1000.0; }
  std::string Describe() const override { return "counting source"; }
  std::optional<Rig> OwnRig() const override { return rig_; }

 protected:
  void OpenImpl() override {
    cameras_.clear();
    for (const Camera& camera : rig_.cameras()) cameras_.push_back({camera.name, camera.model.width, camera.model.height});
  }
  bool ProduceNext(uint64_t index, FrameSet& set, std::vector<std::shared_ptr<FrameBuffer>>& buffers) override {
    if (index >= frames_) return false;
    for (size_t c = 0; c < buffers.size(); ++c) {
      std::memset(buffers[c]->data(), 7, buffers[c]->pixels.size());
      set.frames[c].timestamp_ns = static_cast<int64_t>(index) * 1'000'000;
      set.frames[c].valid = true;
    }
    return true;
  }

 private:
  uint64_t frames_;
  Rig rig_ = testing::ThesisRig(2);
};

std::string MessageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(SourceRegistry, ASchemeRegisteredAtRunTimeOpensThroughSession) {
  RegisterSourceScheme({"counting", "\"counting:<frames>\"",
                        [](const std::string& spec, const std::string& rest, const SourceOptions& options) {
                          IRMOCAP_THROW_CHECK(!rest.empty()) << "source '" << spec << "' needs a frame count";
                          return std::make_unique<CountingSource>(std::stoull(rest), options);
                        }});
  ASSERT_TRUE(HasSourceScheme("counting"));
  Session session(SessionOptions{.source = "counting:5"});
  EXPECT_EQ(session.rig().size(), 2u);  // the source's own rig
  session.Start();
  session.Wait();
  EXPECT_EQ(session.Stats().frames_processed, 5u);
  EXPECT_NE(MessageOf([] { Session s(SessionOptions{.source = "counting:"}); }).find("needs a frame count"),
            std::string::npos);
  // Its usage joins the unknown-scheme message, beside the built-in ones.
  EXPECT_NE(MessageOf([] { OpenSource("nope:x", {}); }).find("\"counting:<frames>\""), std::string::npos);
  ASSERT_TRUE(UnregisterSourceScheme("counting"));
  EXPECT_NE(MessageOf([] { Session s(SessionOptions{.source = "counting:5"}); }).find("unknown source 'counting:5'"),
            std::string::npos);
}

TEST(SourceRegistry, TheBuiltInSchemesAreRegisteredByTheirLayers) {
  RegisterLinkedSourceSchemes();
  const std::vector<std::string> names = SourceSchemeNames();
  for (const char* name : {"aravis", "replay", "synthetic", "v4l2"})
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
  bool dds_built = false;
  for (const BuildFeature& feature : BuildFeatures()) dds_built |= feature.name == "dds" && feature.enabled;
  // The dds layer registers "dds" only when this build has Cyclone DDS.
  EXPECT_EQ(std::find(names.begin(), names.end(), "dds") != names.end(), dds_built);
  // A bare scheme name is a scheme only where the scheme allows it; otherwise it is a folder.
  EXPECT_EQ(OpenSource("synthetic", {})->Describe(), "synthetic source");
  EXPECT_EQ(OpenSource("v4l2", {})->Describe(), "replay of v4l2");
}

TEST(SourceRegistry, RejectsBadSchemes) {
  EXPECT_THROW(RegisterSourceScheme({"", "", [](auto&, auto&, auto&) { return nullptr; }}), std::invalid_argument);
  EXPECT_THROW(RegisterSourceScheme({"a:b", "", [](auto&, auto&, auto&) { return nullptr; }}), std::invalid_argument);
  EXPECT_THROW(RegisterSourceScheme({"empty", "", nullptr}), std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
