// The restart behind RestartWithHugePageHeap; a marker variable makes it happen once.
#include "client/huge_page_heap.h"

#include <stdlib.h>
#include <unistd.h>

#include <string>

namespace posefair {

void RestartWithHugePageHeap(char** argv) {
#if defined(__linux__) && defined(__GLIBC__)
  constexpr char kMarker[] = "POSEFAIR_HUGE_PAGE_HEAP";
  if (getenv(kMarker) != nullptr) return;
  setenv(kMarker, "1", 1);
  const char* tunables = getenv("GLIBC_TUNABLES");
  std::string value = tunables != nullptr && *tunables != '\0' ? std::string(tunables) + ":" : "";
  value += "glibc.malloc.hugetlb=1";
  setenv("GLIBC_TUNABLES", value.c_str(), 1);
  execv("/proc/self/exe", argv);
  // Still here: no /proc, or the exec was refused. Run on with the heap as it is.
#else
  (void)argv;
#endif
}

}  // namespace posefair
