// ThreadSanitizer builds only: GLib's mutexes and conditions run on futexes inside libglib, which is
// not instrumented, so TSan would see no order between the threads that GStreamer hands buffers
// and settings across (every appsink pull, queue and object lock would look like a race). These
// wrappers, linked into the test executables, take the calls libgstreamer and our code make through
// the dynamic linker, run GLib's own function and tell TSan what it ordered.
#include <glib.h>

#include <dlfcn.h>

extern "C" {
void __tsan_acquire(void* addr);
void __tsan_release(void* addr);
}

namespace {
template <class F>
F real(const char* name) {
  static_assert(sizeof(F) == sizeof(void*));
  void* p = dlsym(RTLD_NEXT, name);
  if (!p) __builtin_trap();
  F f;
  __builtin_memcpy(&f, &p, sizeof(p));
  return f;
}
}  // namespace

#define DTT_LOCK_WRAP(type, lock, unlock, trylock)                                          \
  extern "C" void lock(type* m) {                                                           \
    static auto f = real<void (*)(type*)>(#lock);                                           \
    f(m);                                                                                   \
    __tsan_acquire(m);                                                                      \
  }                                                                                         \
  extern "C" void unlock(type* m) {                                                         \
    static auto f = real<void (*)(type*)>(#unlock);                                         \
    __tsan_release(m);                                                                      \
    f(m);                                                                                   \
  }                                                                                         \
  extern "C" gboolean trylock(type* m) {                                                    \
    static auto f = real<gboolean (*)(type*)>(#trylock);                                    \
    const gboolean ok = f(m);                                                               \
    if (ok) __tsan_acquire(m);                                                              \
    return ok;                                                                              \
  }

DTT_LOCK_WRAP(GMutex, g_mutex_lock, g_mutex_unlock, g_mutex_trylock)
DTT_LOCK_WRAP(GRecMutex, g_rec_mutex_lock, g_rec_mutex_unlock, g_rec_mutex_trylock)

extern "C" void g_rw_lock_writer_lock(GRWLock* l) {
  static auto f = real<void (*)(GRWLock*)>("g_rw_lock_writer_lock");
  f(l);
  __tsan_acquire(l);
}
extern "C" void g_rw_lock_writer_unlock(GRWLock* l) {
  static auto f = real<void (*)(GRWLock*)>("g_rw_lock_writer_unlock");
  __tsan_release(l);
  f(l);
}
extern "C" void g_rw_lock_reader_lock(GRWLock* l) {
  static auto f = real<void (*)(GRWLock*)>("g_rw_lock_reader_lock");
  f(l);
  __tsan_acquire(l);
}
extern "C" void g_rw_lock_reader_unlock(GRWLock* l) {
  static auto f = real<void (*)(GRWLock*)>("g_rw_lock_reader_unlock");
  __tsan_release(l);
  f(l);
}

// A wait gives the mutex up and takes it back.
extern "C" void g_cond_wait(GCond* c, GMutex* m) {
  static auto f = real<void (*)(GCond*, GMutex*)>("g_cond_wait");
  __tsan_release(m);
  f(c, m);
  __tsan_acquire(m);
}
extern "C" gboolean g_cond_wait_until(GCond* c, GMutex* m, gint64 end_time) {
  static auto f = real<gboolean (*)(GCond*, GMutex*, gint64)>("g_cond_wait_until");
  __tsan_release(m);
  const gboolean r = f(c, m, end_time);
  __tsan_acquire(m);
  return r;
}
