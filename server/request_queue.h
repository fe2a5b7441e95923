// The order in which the TCP server's workers take requests. The load test's slowest goals spent
// 62-83 % of their latency queued behind other requests for one of the two workers
// (docs/performance.md, "the server's goal latency decomposed"), while a controller's robot waits
// on a goal or a path and only a planner's caller waits on a cost. So the ops a robot waits on to
// move (goal, path, plan_joint) go first, first come first served within each lane. Each
// connection has one request in flight at a time, so a connection's replies keep its order, and the
// other lane waits for at most as many urgent requests as there are connections.
#pragma once

#include <deque>
#include <functional>
#include <mutex>
#include <string_view>

namespace scenic::server {

class RequestQueue {
 public:
  using Job = std::function<void()>;
  void Push(Job job, bool urgent) {
    std::lock_guard lock(mutex_);
    (urgent ? urgent_ : other_).push_back(std::move(job));
  }
  // The oldest urgent job, else the oldest other; an empty job when none is queued. Call once per
  // Push (each pushed job is posted to the workers as one Pop).
  Job Pop() {
    std::lock_guard lock(mutex_);
    std::deque<Job>& lane = !urgent_.empty() ? urgent_ : other_;
    if (lane.empty()) return {};
    Job job = std::move(lane.front());
    lane.pop_front();
    return job;
  }

 private:
  std::mutex mutex_;
  std::deque<Job> urgent_, other_;
};

// Whether a request line asks for goal, path or plan_joint, read from its "op" field without
// parsing the rest; a line it does not understand is not urgent (HandleLine then says what is wrong).
bool IsUrgentRequest(std::string_view line);

}  // namespace scenic::server
