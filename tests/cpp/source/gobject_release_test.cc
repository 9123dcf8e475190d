// ReleaseAsSoleOwner: a GObject that a signal emission still holds on another thread is
// finalized on the releasing thread once the emission lets go, not by the emission's own
// release. (Aravis' GigE device finalizes by joining its heartbeat thread, which emits
// "control-lost": finalized there, it joined itself and GLib aborted the process.) Shown with
// Aravis' in-process fake device and a real emission held open by a handler.
#include "irmocap/source/gobject_release.h"

#include <arv.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <future>
#include <thread>

namespace irmocap {
namespace {

struct FinalizedOn {
  std::atomic<bool> done{false};
  std::thread::id thread;
};

void RecordFinalizingThread(gpointer data, GObject* /*where_the_object_was*/) {
  auto* finalized = static_cast<FinalizedOn*>(data);
  finalized->thread = std::this_thread::get_id();
  finalized->done = true;
}

// A "control-lost" handler that keeps its emission (and so the emission's reference to the
// device) open until the test lets it go.
struct HeldEmission {
  std::promise<void> entered;
  std::shared_future<void> let_go;
  static void OnControlLost(ArvDevice* /*device*/, gpointer data) {
    auto* held = static_cast<HeldEmission*>(data);
    held->entered.set_value();
    held->let_go.wait();
  }
};

// Returns the thread the device was finalized on, with `release` run on a thread of its own
// while an emission on a third thread holds the device.
template <typename Release>
std::thread::id FinalizingThreadWhileAnEmissionHoldsIt(Release release, std::thread::id* releasing_thread,
                                                       std::thread::id* emitting_thread) {
  GError* error = nullptr;
  ArvDevice* device = arv_fake_device_new("RELEASE-TEST", &error);
  if (!device) {
    ADD_FAILURE() << "no fake device: " << (error ? error->message : "?");
    g_clear_error(&error);
    return {};
  }
  FinalizedOn finalized;
  g_object_weak_ref(G_OBJECT(device), RecordFinalizingThread, &finalized);
  std::promise<void> let_go;
  HeldEmission held{{}, let_go.get_future().share()};
  g_signal_connect(device, "control-lost", G_CALLBACK(HeldEmission::OnControlLost), &held);

  std::thread emitter([&] {
    *emitting_thread = std::this_thread::get_id();
    g_signal_emit_by_name(device, "control-lost");  // the way Aravis' heartbeat thread does
  });
  held.entered.get_future().wait();
  std::thread releaser([&] {
    *releasing_thread = std::this_thread::get_id();
    release(G_OBJECT(device));
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the release is under way
  let_go.set_value();
  emitter.join();
  releaser.join();
  EXPECT_TRUE(finalized.done);
  return finalized.thread;
}

TEST(ReleaseAsSoleOwner, FinalizesOnTheReleasingThreadNotOnAThreadWhoseEmissionStillHeldTheObject) {
  std::thread::id releasing, emitting;
  const std::thread::id finalizing = FinalizingThreadWhileAnEmissionHoldsIt(
      [](GObject* object) { EXPECT_TRUE(ReleaseAsSoleOwner(object, 5'000'000'000)); }, &releasing, &emitting);
  EXPECT_EQ(finalizing, releasing);
  EXPECT_NE(finalizing, emitting);
}

// The hazard itself, so that the test above shows something: a plain release leaves the last
// reference to the emission, and the object is finalized on the emitting thread.
TEST(ReleaseAsSoleOwner, APlainReleaseLetsTheEmittingThreadFinalize) {
  std::thread::id releasing, emitting;
  const std::thread::id finalizing =
      FinalizingThreadWhileAnEmissionHoldsIt([](GObject* object) { g_object_unref(object); }, &releasing, &emitting);
  EXPECT_EQ(finalizing, emitting);
}

TEST(ReleaseAsSoleOwner, GivesUpWaitingForAnotherOwnerAndStillReleasesItsReference) {
  GError* error = nullptr;
  ArvDevice* device = arv_fake_device_new("RELEASE-TEST", &error);
  ASSERT_NE(device, nullptr) << (error ? error->message : "?");
  FinalizedOn finalized;
  g_object_weak_ref(G_OBJECT(device), RecordFinalizingThread, &finalized);
  g_object_ref(device);  // another owner that does not let go
  EXPECT_FALSE(ReleaseAsSoleOwner(G_OBJECT(device), 20'000'000));
  EXPECT_FALSE(finalized.done);
  EXPECT_EQ(g_atomic_int_get(&G_OBJECT(device)->ref_count), 1u);
  g_object_unref(device);
  EXPECT_TRUE(finalized.done);
}

}  // namespace
}  // namespace irmocap
