#include "irmocap/source/gobject_release.h"

#include <chrono>
#include <thread>

#include "irmocap/util/clock.h"

namespace irmocap {

bool ReleaseAsSoleOwner(GObject* object, int64_t max_wait_ns) {
  if (!object) return true;
  const int64_t give_up_ns = SteadyNowNs() + max_wait_ns;
  bool sole_owner = true;
  // `ref_count` is a public field of GObject; GLib changes it atomically.
  while (g_atomic_int_get(&object->ref_count) > 1) {
    if (SteadyNowNs() >= give_up_ns) {
      sole_owner = false;
      break;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  g_object_unref(object);
  return sole_owner;
}

}  // namespace irmocap
