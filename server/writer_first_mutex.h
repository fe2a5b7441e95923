// A shared mutex that lets a waiting writer in before readers that come after it.
//
// std::shared_mutex is a pthread read-write lock with the default kind, which on glibc prefers
// readers: while queries keep overlapping, an observation waiting for the exclusive lock waits
// until they happen to leave a gap. Measured on the load test with 8 worker threads: observe_points
// p99 626-658 ms (149 ms with 2), and goals rarely iterated because the map rarely changed. This
// one is glibc's writer-preferring kind: a waiting writer blocks new readers, so an observation
// waits at most for the queries already running.
//
// Not recursive for readers: a thread holding the shared lock must not take it again (with a
// writer waiting in between, that deadlocks). The session never does.
#pragma once

#include <pthread.h>

#include <system_error>

namespace scenic::server {

class WriterFirstSharedMutex {
 public:
  WriterFirstSharedMutex() {
    pthread_rwlockattr_t attributes;
    pthread_rwlockattr_init(&attributes);
    pthread_rwlockattr_setkind_np(&attributes, PTHREAD_RWLOCK_PREFER_WRITER_NONRECURSIVE_NP);
    const int status = pthread_rwlock_init(&lock_, &attributes);
    pthread_rwlockattr_destroy(&attributes);
    if (status != 0) throw std::system_error(status, std::generic_category(), "WriterFirstSharedMutex");
  }
  ~WriterFirstSharedMutex() { pthread_rwlock_destroy(&lock_); }
  WriterFirstSharedMutex(const WriterFirstSharedMutex&) = delete;
  WriterFirstSharedMutex& operator=(const WriterFirstSharedMutex&) = delete;

  // The SharedMutex requirements, as std::unique_lock and std::shared_lock use them.
  void lock() { Check(pthread_rwlock_wrlock(&lock_)); }
  bool try_lock() { return pthread_rwlock_trywrlock(&lock_) == 0; }
  void unlock() { pthread_rwlock_unlock(&lock_); }
  void lock_shared() { Check(pthread_rwlock_rdlock(&lock_)); }
  bool try_lock_shared() { return pthread_rwlock_tryrdlock(&lock_) == 0; }
  void unlock_shared() { pthread_rwlock_unlock(&lock_); }

 private:
  static void Check(int status) {
    if (status != 0) throw std::system_error(status, std::generic_category(), "WriterFirstSharedMutex");
  }
  pthread_rwlock_t lock_;
};

}  // namespace scenic::server
