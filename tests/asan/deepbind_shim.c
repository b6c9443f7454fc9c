/* Preloaded (before the sanitizer runtimes) when .ci/run runs the runtime's tests under
 * ASan/UBSan: CasADi opens its plugins with RTLD_DEEPBIND, which the ASan runtime refuses;
 * this dlopen drops that one flag and calls the real dlopen. Test tooling only: nothing of
 * roboadapt links it. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stddef.h>
void *dlopen(const char *file, int flags) {
  static void *(*real)(const char *, int) = NULL;
  if (!real) real = (void *(*)(const char *, int))dlsym(RTLD_NEXT, "dlopen");
  return real(file, flags & ~RTLD_DEEPBIND);
}
