// Renders a small simulator session, replays it through irmocap::Session and prints the
// 3D markers of every frame. Exit code 0 only if every frame had markers.
#include <irmocap/irmocap.h>

#include <cstdio>
#include <filesystem>
#include <random>

int main(int argc, char** argv) {
  const std::filesystem::path folder = argc > 1 ? argv[1] : std::filesystem::temp_directory_path() / "irmocap_consumer";
  std::filesystem::remove_all(folder);
  std::vector<irmocap::Camera> cameras;
  for (int i = 0; i < 2; ++i) {
    irmocap::Camera camera;
    camera.name = "cam" + std::to_string(i);
    camera.model = irmocap::CameraModel{640, 480, 620.0, 620.0, 319.5, 239.5, {}};
    camera.cam_from_world = irmocap::Rigid3::LookAt(irmocap::Vec3d(3500, i == 0 ? -800 : 800, 1300),
                                                    irmocap::Vec3d(0, 0, 1000), irmocap::Vec3d(0, 0, 1));
    cameras.push_back(camera);
  }
  const irmocap::Rig rig(cameras);
  irmocap::SyntheticScene scene;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-600.0, 600.0);
  for (int f = 0; f < 5; ++f) {
    std::vector<irmocap::Vec3d> markers;
    for (int m = 0; m < 8; ++m) markers.emplace_back(u(rng), u(rng), 1000 + u(rng));
    scene.markers_in_world.push_back(markers);
  }
  irmocap::WriteSyntheticSession(folder, rig, scene, irmocap::SyntheticOptions{});

  irmocap::Session session(irmocap::SessionOptions{.source = "replay:" + folder.string()});
  int frames_with_markers = 0, frames = 0;
  session.OnFrame([&](const irmocap::FrameContext& fc) {
    ++frames;
    std::printf("frame %llu:", static_cast<unsigned long long>(fc.index));
    for (const irmocap::Marker3D& m : fc.reconstruction.markers) {
      std::printf(" (%.1f %.1f %.1f)", m.position.x, m.position.y, m.position.z);
    }
    std::printf("\n");
    frames_with_markers += !fc.reconstruction.markers.empty();
  });
  session.Start();
  session.Wait();
  std::filesystem::remove_all(folder);
  std::printf("irmocap %s: %d of %d frames with 3D markers\n", IRMOCAP_VERSION_STRING, frames_with_markers, frames);
  return frames == 5 && frames_with_markers == 5 ? 0 : 1;
}
