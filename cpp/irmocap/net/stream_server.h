#pragma once
// The base of every streaming server (VRPN, NatNet, VMC, ...). Publish() is called on the pipeline
// thread and never waits: it copies the frame into a small ring of pre-allocated frames; the
// server's own thread sends the newest frame. When the sender falls behind, the oldest unsent
// frames are dropped (counted): a slow or vanished client never stalls the pipeline.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "irmocap/net/stream_frame.h"

namespace irmocap {

struct StreamServerStats {
  uint64_t published = 0;  // frames handed to Publish
  uint64_t sent = 0;       // frames the sender thread sent
  uint64_t dropped = 0;    // frames the sender never got to (it was behind)
  uint64_t send_errors = 0;
  // Clients connected now, where the protocol knows them (VRPN, NatNet unicast); nullopt where it
  // cannot (multicast receivers, a send-only protocol such as VMC).
  std::optional<uint64_t> clients;
};

class StreamServer {
 public:
  explicit StreamServer(StreamDescription description, size_t queue_frames = 4);
  virtual ~StreamServer();
  StreamServer(const StreamServer&) = delete;
  StreamServer& operator=(const StreamServer&) = delete;

  virtual std::string Name() const = 0;
  // Opens sockets and starts the sender thread. Throws std::runtime_error naming the address
  // (and what to do) when it cannot bind.
  void Start();
  void Stop();
  bool IsRunning() const { return running_; }
  // Pipeline thread: never blocks.
  void Publish(const StreamFrame& frame);
  StreamServerStats Stats() const;
  const StreamDescription& description() const { return description_; }
  // Any thread. Clients connected now; nullopt when the protocol does not know its receivers.
  virtual std::optional<uint64_t> ClientsConnected() const { return std::nullopt; }

 protected:
  // On the server's thread.
  virtual void Open() = 0;    // bind sockets (throws)
  virtual void Close() = 0;
  virtual void Send(const StreamFrame& frame) = 0;
  // Called on the server's thread about every `PollIntervalMs()` when no frame is waiting
  // (requests from clients, keep-alives); default: nothing.
  virtual void Poll() {}
  virtual int PollIntervalMs() const { return 10; }
  void CountSendError() { send_errors_.fetch_add(1, std::memory_order_relaxed); }

 private:
  void Loop();

  StreamDescription description_;
  std::vector<StreamFrame> ring_;
  uint64_t head_ = 0;  // next slot Publish writes (frames published)
  uint64_t tail_ = 0;  // next frame the sender takes
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::atomic<bool> running_{false};
  bool stop_ = false;
  std::thread thread_;
  std::atomic<uint64_t> sent_{0}, dropped_{0}, send_errors_{0};
};

}  // namespace irmocap
