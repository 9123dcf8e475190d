// The "synthetic" source scheme: the simulator's actor walking in front of the thesis rig. It lives
// in the engine because the actor is the skeleton layer's.
#include <cmath>
#include <sstream>

#include "irmocap/camera/thesis_rig.h"
#include "irmocap/engine/source_schemes.h"
#include "irmocap/skeleton/synthetic_actor.h"
#include "irmocap/source/source_registry.h"
#include "irmocap/source/synthetic.h"
#include "irmocap/util/check.h"

namespace irmocap {
namespace {

// "cameras=2,width=640,..." -> the synthetic source: the simulator's actor walking (4 s loop)
// in front of the thesis rig.
std::unique_ptr<FrameSource> OpenSyntheticSource(const std::string& spec, const std::string& text,
                                                 const SourceOptions& options) {
  int cameras = 2, width = 640, height = 480, frames = 1200;
  double fps = 120.0;
  std::istringstream in(text);
  std::string pair;
  while (std::getline(in, pair, ',')) {
    if (pair.empty()) continue;
    const auto eq = pair.find('=');
    const std::string key = pair.substr(0, eq), value = eq == std::string::npos ? "" : pair.substr(eq + 1);
    double number = 0.0;
    size_t used = 0;
    try {
      number = std::stod(value, &used);
    } catch (...) {
      used = 0;
    }
    IRMOCAP_THROW_CHECK(eq != std::string::npos && used == value.size() && number > 0.0)
        << "source '" << spec << "': '" << pair << "' is not key=positive number (keys: cameras, width, height, fps, frames)";
    if (key == "cameras") {
      cameras = static_cast<int>(number);
    } else if (key == "width") {
      width = static_cast<int>(number);
    } else if (key == "height") {
      height = static_cast<int>(number);
    } else if (key == "fps") {
      fps = number;
    } else if (key == "frames") {
      frames = static_cast<int>(number);
    } else {
      IRMOCAP_THROW_CHECK(false) << "source '" << spec << "': unknown key '" << key
                                 << "' (keys: cameras, width, height, fps, frames)";
    }
  }
  IRMOCAP_THROW_CHECK(cameras >= 1 && cameras <= 16 && width >= 16 && height >= 16 && frames >= 1)
      << "source '" << spec << "': needs 1-16 cameras, images of at least 16x16 and at least 1 frame";
  ThesisRigOptions rig_options;
  rig_options.width = width;
  rig_options.height = height;
  rig_options.focal_px = 620.0 * width / 640.0;
  const Rig rig = ThesisRig(cameras, rig_options);
  const SyntheticActor actor;
  SyntheticScene scene;
  scene.fps = fps;
  ActorFrame pose;
  for (int f = 0; f < frames; ++f) {
    actor.Pose(ActorMotion::kWalking, std::fmod(f / fps, 4.0), &pose);
    scene.markers_in_world.push_back(pose.markers_mm);
  }
  return std::make_unique<SyntheticSource>(rig, std::move(scene), SyntheticOptions{}, options);
}

}  // namespace

void RegisterSyntheticSourceScheme() {
  RegisterSourceScheme({"synthetic", "\"synthetic\" (the simulator; \"synthetic:cameras=2,width=640,height=480,fps=120,frames=1200\")",
                        [](const std::string& spec, const std::string& rest, const SourceOptions& options) {
                          return OpenSyntheticSource(spec, rest, options);
                        },
                        /*bare=*/true});
}

}  // namespace irmocap
