#include "server/writer_first_mutex.h"

#include <atomic>
#include <chrono>
#include <mutex>
#include <shared_mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace scenic::server {
namespace {

using Clock = std::chrono::steady_clock;

// Two readers hold the lock in overlapping turns (5 ms each, offset by half a turn) for ~1 s, so
// the lock is never free of readers until they stop. A writer arriving 50 ms in must get in long
// before they stop (a reader-preferring lock, std::shared_mutex on glibc, lets it in only after
// the last reader: ~950 ms). A liveness check with a wide margin, not a timing measurement.
template <typename Mutex>
double WriterWaitSeconds() {
  Mutex mutex;
  std::atomic<bool> writer_done{false};
  const auto start = Clock::now();
  auto reader = [&](int offset_us) {
    std::this_thread::sleep_for(std::chrono::microseconds(offset_us));
    while (Clock::now() - start < std::chrono::seconds(1)) {
      std::shared_lock lock(mutex);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  };
  std::vector<std::thread> readers;
  readers.emplace_back(reader, 0);
  readers.emplace_back(reader, 2500);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const auto asked = Clock::now();
  double waited = 0;
  {
    std::unique_lock lock(mutex);
    waited = std::chrono::duration<double>(Clock::now() - asked).count();
    writer_done = true;
  }
  for (std::thread& t : readers) t.join();
  EXPECT_TRUE(writer_done);
  return waited;
}

TEST(WriterFirstSharedMutexTest, AWaitingWriterIsNotStarvedByOverlappingReaders) {
  EXPECT_LT(WriterWaitSeconds<WriterFirstSharedMutex>(), 0.5);
}

TEST(WriterFirstSharedMutexTest, ReadersShareWritersExclude) {
  WriterFirstSharedMutex mutex;
  {
    std::shared_lock first(mutex);
    std::shared_lock second(mutex, std::try_to_lock);
    EXPECT_TRUE(second.owns_lock());  // readers share
    std::unique_lock writer(mutex, std::try_to_lock);
    EXPECT_FALSE(writer.owns_lock());  // a writer waits for them
  }
  std::unique_lock writer(mutex);
  std::shared_lock reader(mutex, std::try_to_lock);
  EXPECT_FALSE(reader.owns_lock());  // and excludes readers
}

}  // namespace
}  // namespace scenic::server
