#include "irmocap/io/streaming_writer.h"

#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstring>

#include "irmocap/io/csm.h"
#include "irmocap/io/trc.h"
#include "irmocap/util/atomic_file.h"
#include "irmocap/util/check.h"

namespace irmocap {

const char* ToString(TrajectoryFormat format) { return format == TrajectoryFormat::kTrc ? "trc" : "csm"; }

TrajectoryFormat TrajectoryFormatFromName(const std::string& name) {
  std::string lower = name;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower == "trc") return TrajectoryFormat::kTrc;
  if (lower == "csm") return TrajectoryFormat::kCsm;
  IRMOCAP_THROW_CHECK(false) << "unknown trajectory format '" << name << "': choose 'trc' or 'csm'";
}

StreamingTrajectoryWriter::StreamingTrajectoryWriter(std::filesystem::path path, TrajectoryFormat format,
                                                     MarkerTrajectories meta, bool overwrite)
    : path_(std::move(path)), format_(format), meta_(std::move(meta)), overwrite_(overwrite) {
  meta_.num_frames = 0;
  meta_.positions_mm.clear();
  meta_.Check(ToString(format_), format_ == TrajectoryFormat::kCsm ? " \t\n\r$" : "\t\n\r");
  RefuseOverwrite(path_, overwrite_);
  partial_ = path_.string() + ".partial";
  body_ = std::fopen(partial_.c_str(), "w+b");  // read back by Finish()
  if (!body_) Fail("cannot create the partial file " + partial_.string(), errno);
  row_.reserve(64 + 40 * meta_.labels.size());
}

StreamingTrajectoryWriter::~StreamingTrajectoryWriter() {
  if (body_) std::fclose(body_);
}

void StreamingTrajectoryWriter::Fail(const std::string& what, int err) {
  IRMOCAP_THROW(FileError) << path_.string() << ": " << what << " (" << std::strerror(err) << "); the "
                           << frames_ << " frames written so far are in " << partial_.string();
}

void StreamingTrajectoryWriter::Append(std::span<const Vec3d> positions) {
  IRMOCAP_THROW_CHECK(!finished_ && body_) << path_.string() << ": the export is finished; start a new one";
  IRMOCAP_THROW_CHECK(positions.size() == meta_.labels.size())
      << path_.string() << ": a frame has " << positions.size() << " positions for " << meta_.labels.size() << " labels";
  row_.clear();
  if (format_ == TrajectoryFormat::kTrc) {
    AppendTrcRow(row_, meta_.first_frame, meta_.rate_hz, frames_, positions);
  } else {
    AppendCsmRow(row_, meta_.first_frame + frames_, positions);
  }
  if (std::fwrite(row_.data(), 1, row_.size(), body_) != row_.size()) Fail("writing failed", errno);
  ++frames_;
}

void StreamingTrajectoryWriter::Finish() {
  IRMOCAP_THROW_CHECK(!finished_ && body_) << path_.string() << ": the export is already finished";
  IRMOCAP_THROW_CHECK(frames_ > 0) << path_.string() << ": no frames to write";
  if (std::fflush(body_) != 0) Fail("writing failed", errno);
  RefuseOverwrite(path_, overwrite_);  // someone may have created it meanwhile
  const std::string header = format_ == TrajectoryFormat::kTrc
                                 ? TrcHeader(path_.filename().string(), meta_, frames_)
                                 : CsmHeader(path_.filename().string(), meta_, frames_);
  auto created = CreateTemporaryBeside(path_);  // a new file of a random name (O_EXCL)
  const int temp_fd = created.first;
  const std::filesystem::path temp = created.second;
  std::FILE* out = ::fdopen(temp_fd, "wb");
  if (!out) {
    const int err = errno;
    ::close(temp_fd);
    std::filesystem::remove(temp);
    Fail("cannot create the temporary file " + temp.string(), err);
  }
  auto abort_with = [&](const char* what) {
    const int err = errno;
    std::fclose(out);
    std::filesystem::remove(temp);
    Fail(what, err);
  };
  if (std::fwrite(header.data(), 1, header.size(), out) != header.size()) abort_with("writing failed");
  std::rewind(body_);
  std::vector<char> chunk(1 << 16);
  while (true) {
    const size_t n = std::fread(chunk.data(), 1, chunk.size(), body_);
    if (n > 0 && std::fwrite(chunk.data(), 1, n, out) != n) abort_with("writing failed");
    if (n < chunk.size()) break;
  }
  if (std::ferror(body_)) abort_with("reading the partial file failed");
  if (std::fflush(out) != 0 || ::fsync(::fileno(out)) != 0) abort_with("flushing to disk failed");
  if (std::fclose(out) != 0) {
    const int err = errno;
    std::filesystem::remove(temp);
    Fail("closing failed", err);
  }
  if (std::rename(temp.c_str(), path_.c_str()) != 0) {
    const int err = errno;
    std::filesystem::remove(temp);
    Fail("rename into place failed", err);
  }
  std::fclose(body_);
  body_ = nullptr;
  std::filesystem::remove(partial_);
  finished_ = true;
}

}  // namespace irmocap
