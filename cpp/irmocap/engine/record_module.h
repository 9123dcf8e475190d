#pragma once
// Records a running session (Recorder, source/recorder.h) while it tracks: a module that hands
// every frame set the pipeline processes to the recorder's bounded queue and returns at once.
// The images are not copied (the queue holds the source's pooled buffers: see Recorder for the
// pool size a live source then needs). The recorder is created in Configure(), i.e. when the
// module is added to a session, so a folder that exists or cannot be created fails there.
//
//   auto record = std::make_shared<RecordModule>("rec/take1", RecorderOptions{});
//   session.AddModule(record);          // after the built-in stages: records what they saw
//   session.Start(); ...; session.Stop();
//   RecorderStatus status = record->Finish();   // commits the folder
#include <filesystem>
#include <memory>

#include "irmocap/engine/module.h"
#include "irmocap/source/recorder.h"

namespace irmocap {

class RecordModule : public Module {
 public:
  RecordModule(std::filesystem::path folder, RecorderOptions options = {});
  ~RecordModule() override;
  std::string Name() const override { return "record"; }
  void Configure(const ModuleSetup& setup) override;
  void Process(FrameContext& frame) override;

  // True once max_frames were recorded or a failure stopped the recording.
  bool Done() const;
  // Writes what is queued and commits the folder (see Recorder::Finish). Safe to call twice.
  RecorderStatus Finish();
  RecorderStatus Status() const;

 private:
  std::filesystem::path folder_;
  RecorderOptions options_;
  std::unique_ptr<Recorder> recorder_;
};

}  // namespace irmocap
