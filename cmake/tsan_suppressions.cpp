// Compiled into every kitt target of a ThreadSanitizer build (KITT_SANITIZE=thread), so the
// suppressions hold however a test or process is started (ctest, ./kitt, a test spawning
// kitt-controller, ...). TSan reads this hook at start-up, before TSAN_OPTIONS' suppressions=.
//
// g_static_rec_mutex_lock: LCM 1.3.1 guards its subscriptions with glib's deprecated
// GStaticRecMutex, whose GRecMutex glib allocates lazily on first use, under its futex-based
// g_once_mutex, and publishes with g_atomic_pointer_set (glib 2.74). glib is not instrumented, so
// TSan sees neither the futex nor the atomic: when LCM's receive thread (T1) made the first lock,
// the main thread's pthread_mutex_lock on that GRecMutex is reported as racing with T1's malloc
// of it (seen in kitt-controller, kitt-learner and kitt-sim, at the first subscribe after the
// receive thread started). A race with any kitt frame on either stack is still reported.
extern "C" const char* __tsan_default_suppressions();

extern "C" const char* __tsan_default_suppressions() {
  return "race:g_static_rec_mutex_lock\n";
}
