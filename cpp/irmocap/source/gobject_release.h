#pragma once
// Dropping the last reference to a GObject that another library thread may be signalling from.
//
// A GLib signal emission holds a reference to its instance while it runs. If another thread
// drops what it believes is the last reference during that time, the emission's own release
// becomes the last one and the object is finalized on the emitting thread. For an Aravis GigE
// device that thread is its heartbeat thread (it emits "control-lost"), and the device's
// finalize joins the heartbeat thread: a thread joining itself, which GLib answers with
// "g_system_thread_wait: Resource deadlock avoided" and an abort of the whole process. Seen
// once in CI when a camera was lost.

#include <glib-object.h>

#include <cstdint>

namespace irmocap {

// Releases `object` (of which the caller owns one reference) once no other reference is held,
// so that it is finalized on the calling thread; waits at most `max_wait_ns` for other holders
// (a running signal emission lets go within microseconds) and releases regardless after that.
// The caller must first disconnect its handlers from the object's signals: a signal without
// handlers is not emitted at all, so no emission can take a new reference while this waits.
// Returns false when the wait ran out (another holder kept its reference).
bool ReleaseAsSoleOwner(GObject* object, int64_t max_wait_ns);

}  // namespace irmocap
