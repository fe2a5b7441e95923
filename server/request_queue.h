// The order in which the TCP server's workers take requests, and when they start them. The load
// test's slowest goals spent 62-83 % of their latency queued behind other requests for one of the
// two workers (docs/performance.md, "the server's goal latency decomposed"), while a controller's
// robot waits on a goal or a path and only a planner's caller waits on a cost. So
//  - the ops a robot waits on to move (goal, path, plan_joint) are taken first, first come first
//    served within each lane; each connection has one request in flight at a time, so a
//    connection's replies keep its order;
//  - another request does not start while an urgent one is queued or running, for at most
//    `max_yield` after it arrived (then it starts whatever runs): with the priority lanes alone the
//    slowest goals shared the two cores with the `cost` requests started beside them, and their SMC
//    iteration took 105-139 ms instead of ~60 ms alone. The bound keeps the other lane from
//    starving under a stream of goals. A request already started is never interrupted (its reply
//    reads one map version). A zero bound: the lanes only.
#pragma once

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <string_view>

namespace scenic::server {

class RequestQueue {
 public:
  using Job = std::function<void()>;
  using Clock = std::chrono::steady_clock;
  explicit RequestQueue(Clock::duration max_yield = Clock::duration::zero()) : max_yield_(max_yield) {}

  void Push(Job job, bool urgent) {
    std::lock_guard lock(mutex_);
    (urgent ? urgent_ : other_).push_back({std::move(job), Clock::now()});
  }
  // Takes the oldest urgent job, else the oldest other, and runs it on the calling thread (another
  // job first waits while urgent ones are queued or running, at most until max_yield after its
  // Push). Call once per Push (each pushed job is posted to the workers as one turn); returns
  // whether a job ran.
  bool RunNext() {
    std::unique_lock lock(mutex_);
    const bool urgent = !urgent_.empty();
    std::deque<Entry>& lane = urgent ? urgent_ : other_;
    if (lane.empty()) return false;
    Entry entry = std::move(lane.front());
    lane.pop_front();
    if (urgent) {
      ++urgent_running_;
    } else if (max_yield_ > Clock::duration::zero()) {
      changed_.wait_until(lock, entry.pushed + max_yield_, [this] { return urgent_running_ == 0 && urgent_.empty(); });
    }
    lock.unlock();
    struct Done {  // the count falls and the waiting workers look again, also when the job throws
      RequestQueue* queue;
      bool urgent;
      ~Done() {
        if (!urgent) return;
        { std::lock_guard relock(queue->mutex_); --queue->urgent_running_; }
        queue->changed_.notify_all();
      }
    } done{this, urgent};
    entry.job();
    return true;
  }

 private:
  struct Entry {
    Job job;
    Clock::time_point pushed;
  };
  const Clock::duration max_yield_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Entry> urgent_, other_;
  int urgent_running_ = 0;
};

// Whether a request line asks for goal, path or plan_joint, read from its "op" field without
// parsing the rest; a line it does not understand is not urgent (HandleLine then says what is wrong).
bool IsUrgentRequest(std::string_view line);

}  // namespace scenic::server
