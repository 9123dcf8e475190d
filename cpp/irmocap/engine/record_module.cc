#include "irmocap/engine/record_module.h"

#include "irmocap/util/check.h"

namespace irmocap {

RecordModule::RecordModule(std::filesystem::path folder, RecorderOptions options)
    : folder_(std::move(folder)), options_(options) {
  options_.Check();
}

RecordModule::~RecordModule() = default;  // the Recorder finishes (commits) in its destructor

void RecordModule::Configure(const ModuleSetup& setup) {
  IRMOCAP_THROW_CHECK(setup.rig != nullptr && setup.rig->size() > 0) << "RecordModule: the session has no rig";
  IRMOCAP_THROW_CHECK(recorder_ == nullptr) << "RecordModule: already configured (one module records one folder)";
  recorder_ = std::make_unique<Recorder>(folder_, *setup.rig, setup.nominal_fps > 0.0 ? setup.nominal_fps : 100.0,
                                         options_);
}

void RecordModule::Process(FrameContext& frame) {
  if (recorder_ && frame.frames) recorder_->Offer(frame.frames);
}

bool RecordModule::Done() const { return recorder_ && recorder_->Done(); }

RecorderStatus RecordModule::Finish() {
  IRMOCAP_THROW_CHECK(recorder_ != nullptr) << "RecordModule: Finish() before the module was added to a session";
  return recorder_->Finish();
}

RecorderStatus RecordModule::Status() const {
  if (!recorder_) {
    RecorderStatus status;
    status.folder = folder_;
    return status;
  }
  return recorder_->Status();
}

}  // namespace irmocap
