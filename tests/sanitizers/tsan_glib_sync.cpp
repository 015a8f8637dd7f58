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

// A lock call is an acquire once GLib's function returns; an unlock is a release before it runs.
#define DTT_ACQUIRE(type, name)                                    \
  extern "C" void name(type* m) {                                  \
    static auto f = real<void (*)(type*)>(#name);                  \
    f(m);                                                          \
    __tsan_acquire(m);                                             \
  }
#define DTT_RELEASE(type, name)                                    \
  extern "C" void name(type* m) {                                  \
    static auto f = real<void (*)(type*)>(#name);                  \
    __tsan_release(m);                                             \
    f(m);                                                          \
  }
#define DTT_TRY_ACQUIRE(type, name)                                \
  extern "C" gboolean name(type* m) {                              \
    static auto f = real<gboolean (*)(type*)>(#name);              \
    const gboolean ok = f(m);                                      \
    if (ok) __tsan_acquire(m);                                     \
    return ok;                                                     \
  }

DTT_ACQUIRE(GMutex, g_mutex_lock)
DTT_RELEASE(GMutex, g_mutex_unlock)
DTT_TRY_ACQUIRE(GMutex, g_mutex_trylock)
DTT_ACQUIRE(GRecMutex, g_rec_mutex_lock)
DTT_RELEASE(GRecMutex, g_rec_mutex_unlock)
DTT_TRY_ACQUIRE(GRecMutex, g_rec_mutex_trylock)
DTT_ACQUIRE(GRWLock, g_rw_lock_writer_lock)
DTT_RELEASE(GRWLock, g_rw_lock_writer_unlock)
DTT_ACQUIRE(GRWLock, g_rw_lock_reader_lock)
DTT_RELEASE(GRWLock, g_rw_lock_reader_unlock)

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
