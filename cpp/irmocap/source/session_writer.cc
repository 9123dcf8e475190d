#include "irmocap/source/session_writer.h"

#include <cstdio>
#include <fstream>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "irmocap/source/image_checksum.h"
#include "irmocap/source/png_writer.h"
#include "irmocap/util/atomic_file.h"
#include "irmocap/util/check.h"

namespace irmocap {

struct SessionWriter::Videos {
  std::vector<cv::VideoWriter> writers;
  std::vector<std::unique_ptr<PngWriter>> pngs;  // one per camera: cameras may be written in parallel
  std::vector<std::string> png_prefix;          // "<partial>/<cam>/" per camera
};

SessionWriter::SessionWriter(std::filesystem::path folder, Rig rig, double fps, SessionWriterOptions options)
    : folder_(std::move(folder)), rig_(std::move(rig)), options_(options) {
  IRMOCAP_THROW_CHECK(fps > 0.0) << "SessionWriter: fps must be positive";
  IRMOCAP_THROW_CHECK(rig_.size() > 0) << "SessionWriter: the rig has no cameras";
  if (std::filesystem::exists(folder_) && !options_.overwrite) {
    IRMOCAP_THROW(FileError) << folder_.string() << ": already exists; choose another folder or allow overwrite";
  }
  partial_ = folder_.string() + ".partial";
  std::error_code ec;
  std::filesystem::remove_all(partial_, ec);
  if (!std::filesystem::create_directories(partial_, ec) || ec) {
    IRMOCAP_THROW(FileError) << partial_.string() << ": cannot create the folder (" << ec.message() << ")";
  }
  IRMOCAP_THROW_CHECK(options_.png_level >= 0 && options_.png_level <= 12)
      << "SessionWriter: png_level must be 0..12, got " << options_.png_level;
  info_.folder = folder_;
  info_.cameras = rig_.Names();
  info_.fps = fps;
  videos_ = std::make_unique<Videos>();
  crc_by_camera_.assign(rig_.size(), {});
  for (auto& crcs : crc_by_camera_) crcs.reserve(4096);  // as the recorder's timestamps: no allocation per frame
  for (const Camera& camera : rig_.cameras()) {
    if (options_.storage == ImageStorage::kPng) {
      std::filesystem::create_directories(partial_ / camera.name);
      videos_->pngs.push_back(std::make_unique<PngWriter>());
      videos_->png_prefix.push_back((partial_ / camera.name).string() + "/");
    } else {
      const std::string file = camera.name + ".mkv";
      info_.video[camera.name] = file;
      cv::VideoWriter writer;
      const cv::Size size(camera.model.width, camera.model.height);
      if (!writer.open((partial_ / file).string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), fps,
                       size, false)) {
        IRMOCAP_THROW(FileError) << (partial_ / file).string() << ": cannot open an FFV1 video writer";
      }
      videos_->writers.push_back(std::move(writer));
    }
  }
}

SessionWriter::~SessionWriter() {
  if (!committed_) {
    videos_.reset();
    std::error_code ec;
    std::filesystem::remove_all(partial_, ec);
  }
}

void SessionWriter::Write(const std::vector<ImageView>& images, const std::vector<int64_t>& timestamps_ns) {
  IRMOCAP_THROW_CHECK(!committed_) << "SessionWriter: Write() after Commit()";
  IRMOCAP_THROW_CHECK(images.size() == rig_.size() && timestamps_ns.size() == rig_.size())
      << "SessionWriter: need one image and one timestamp per camera (" << rig_.size() << ")";
  const uint64_t frame = info_.frame_count;
  for (size_t c = 0; c < rig_.size(); ++c) WriteCameraImage(frame, c, images[c]);
  info_.timestamps_ns.push_back(timestamps_ns);
  std::vector<uint32_t>& crcs = info_.image_crc32.emplace_back(rig_.size());
  for (size_t c = 0; c < rig_.size(); ++c) crcs[c] = crc_by_camera_[c][frame];
  ++info_.frame_count;
}

size_t SessionWriter::WriteCameraImage(uint64_t frame, size_t c, const ImageView& image, int png_level) {
  IRMOCAP_THROW_CHECK(!committed_) << "SessionWriter: WriteCameraImage() after Commit()";
  IRMOCAP_THROW_CHECK(c < rig_.size()) << "SessionWriter: camera " << c << " of " << rig_.size();
  const CameraModel& model = rig_[c].model;
  IRMOCAP_THROW_CHECK(image.width == model.width && image.height == model.height)
      << "SessionWriter: image of camera '" << rig_[c].name << "' is " << image.width << "x" << image.height
      << " but the rig says " << model.width << "x" << model.height;
  std::vector<uint32_t>& crcs = crc_by_camera_[c];
  if (crcs.size() <= frame) crcs.resize(frame + 1, 0);
  crcs[frame] = ImageCrc32(image);  // of the pixels, whatever the storage: checked on replay
  if (options_.storage == ImageStorage::kPng) {
    char path[4096];
    std::snprintf(path, sizeof(path), "%s%06llu.png", videos_->png_prefix[c].c_str(),
                  static_cast<unsigned long long>(frame));
    return videos_->pngs[c]->Write(path, image, png_level < 0 ? options_.png_level : png_level);
  } else {
    const cv::Mat mat(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.data),
                      static_cast<size_t>(image.stride));
    videos_->writers[c].write(mat);
    return 0;
  }
}

void SessionWriter::CommitRecording(uint64_t frame_count, const std::vector<int64_t>& timestamps_ns,
                                    uint64_t images_written_up_to, const SessionInfo& notes,
                                    const std::vector<std::pair<std::string, std::string>>& extra_files) {
  IRMOCAP_THROW_CHECK(!committed_) << "SessionWriter: CommitRecording() after Commit()";
  const size_t cameras = rig_.size();
  IRMOCAP_THROW_CHECK(timestamps_ns.size() >= frame_count * cameras)
      << "SessionWriter: " << timestamps_ns.size() << " timestamps for " << frame_count << " frames of " << cameras
      << " cameras";
  if (options_.storage == ImageStorage::kPng) {
    for (uint64_t f = frame_count; f < images_written_up_to; ++f) {
      for (size_t c = 0; c < cameras; ++c) {
        char path[4096];
        std::snprintf(path, sizeof(path), "%s%06llu.png", videos_->png_prefix[c].c_str(),
                      static_cast<unsigned long long>(f));
        std::error_code ec;
        std::filesystem::remove(path, ec);
      }
    }
  }
  info_.frame_count = frame_count;
  info_.timestamps_ns.assign(frame_count, std::vector<int64_t>(cameras));
  for (uint64_t f = 0; f < frame_count; ++f)
    for (size_t c = 0; c < cameras; ++c) info_.timestamps_ns[f][c] = timestamps_ns[f * cameras + c];
  info_.image_crc32.assign(frame_count, std::vector<uint32_t>(cameras));
  for (size_t c = 0; c < cameras; ++c) {
    IRMOCAP_THROW_CHECK(crc_by_camera_[c].size() >= frame_count)
        << "SessionWriter: camera '" << rig_[c].name << "' has " << crc_by_camera_[c].size() << " images written of "
        << frame_count << " frames";
    for (uint64_t f = 0; f < frame_count; ++f) info_.image_crc32[f][c] = crc_by_camera_[c][f];
  }
  info_.dropped_frames = notes.dropped_frames;
  info_.dropped_file = notes.dropped_file;
  info_.stopped = notes.stopped;
  for (const auto& [name, text] : extra_files) WriteFileAtomically(partial_ / name, text);
  Commit();
}

std::filesystem::path SessionWriter::TruthFolder() {
  info_.truth_folder = "truth";
  const auto path = partial_ / info_.truth_folder;
  std::filesystem::create_directories(path);
  return path;
}

void SessionWriter::Commit() {
  IRMOCAP_THROW_CHECK(!committed_) << "SessionWriter: Commit() twice";
  for (auto& writer : videos_->writers) writer.release();
  rig_.Save(partial_ / "rig.toml");
  WriteFileAtomically(partial_ / "frames.csv", info_.FramesCsv());
  WriteFileAtomically(partial_ / "session.toml", info_.SessionToml());
  std::error_code ec;
  if (std::filesystem::exists(folder_)) std::filesystem::remove_all(folder_, ec);
  std::filesystem::rename(partial_, folder_, ec);
  if (ec) IRMOCAP_THROW(FileError) << folder_.string() << ": cannot move the finished session into place (" << ec.message() << ")";
  committed_ = true;
}

void WriteSyntheticSession(const std::filesystem::path& folder, const Rig& rig, const SyntheticScene& scene,
                           const SyntheticOptions& options, SessionWriterOptions writer_options) {
  WriteSyntheticSession(folder, rig, scene, options, writer_options, rig, scene.markers_in_world.size());
}

void WriteSyntheticSession(const std::filesystem::path& folder, const Rig& rig, const SyntheticScene& scene,
                           const SyntheticOptions& options, SessionWriterOptions writer_options,
                           const Rig& rendered_after, size_t change_frame) {
  scene.Check();
  IRMOCAP_THROW_CHECK(rendered_after.Names() == rig.Names())
      << "WriteSyntheticSession: the rig rendered after the change must have the same cameras";
  SyntheticRenderer renderer(rig, options);
  SyntheticRenderer renderer_after(rendered_after, options);
  SessionWriter writer(folder, rig, scene.fps, writer_options);
  std::vector<FrameBuffer> buffers;
  std::vector<FrameBuffer*> targets;
  std::vector<ImageView> views;
  for (const Camera& camera : rig.cameras()) buffers.emplace_back(camera.model.width, camera.model.height);
  for (FrameBuffer& buffer : buffers) {
    targets.push_back(&buffer);
    views.push_back(buffer.View());
  }
  std::ostringstream markers_csv, blobs_csv;
  markers_csv << std::setprecision(10) << "frame,marker,name,x_mm,y_mm,z_mm\n";
  blobs_csv << std::setprecision(10)
            << "frame,camera,marker,u_px,v_px,radius_px,depth_mm,state,min_gap_px,nearest_marker,visible_fraction\n";
  std::vector<std::vector<BlobTruth>> truth;
  static const std::vector<Capsule> kNoOccluders;
  std::vector<Vec3d> velocities;
  for (size_t f = 0; f < scene.markers_in_world.size(); ++f) {
    const auto& markers = scene.markers_in_world[f];
    velocities.clear();
    if (options.exposure_s > 0.0) scene.VelocitiesAt(f, &velocities);
    (f < change_frame ? renderer : renderer_after)
        .Render(f, markers, scene.occluders.empty() ? kNoOccluders : scene.occluders[f], targets, &truth, velocities);
    const auto t_ns = static_cast<int64_t>(std::llround(static_cast<double>(f) * 1e9 / scene.fps));
    writer.Write(views, std::vector<int64_t>(rig.size(), t_ns));
    for (size_t m = 0; m < markers.size(); ++m) {
      const std::string name = m < scene.marker_names.size() ? scene.marker_names[m] : "m" + std::to_string(m);
      markers_csv << f << ',' << m << ',' << name << ',' << markers[m].x << ',' << markers[m].y << ',' << markers[m].z
                  << '\n';
    }
    for (size_t c = 0; c < truth.size(); ++c) {
      for (const BlobTruth& b : truth[c]) {
        blobs_csv << f << ',' << rig[c].name << ',' << b.marker << ',' << b.pixel.x << ',' << b.pixel.y << ','
                  << b.radius_px << ',' << b.depth_mm << ',' << ToString(b.state) << ',' << b.min_gap_px << ','
                  << b.nearest_marker << ',' << b.visible_fraction << '\n';
      }
    }
  }
  const auto truth_folder = writer.TruthFolder();
  WriteFileAtomically(truth_folder / "markers3d.csv", markers_csv.str());
  WriteFileAtomically(truth_folder / "blobs.csv", blobs_csv.str());
  writer.Commit();
}

}  // namespace irmocap
