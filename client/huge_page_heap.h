// Starts the CLI again with glibc's heap on transparent huge pages (the tunable
// glibc.malloc.hugetlb=1), which glibc reads only at start-up: a capture's columns, requests
// and text are hundreds of megabytes, and 4 KiB page faults cost as much as the solve.
#ifndef POSEFAIR_CLIENT_HUGE_PAGE_HEAP_H_
#define POSEFAIR_CLIENT_HUGE_PAGE_HEAP_H_

namespace posefair {

// Re-executes this program (/proc/self/exe) with the tunable added to GLIBC_TUNABLES, once:
// returns only when it is already set, or when the exec cannot be made (then the program
// runs on as it is). Measured on a 72 000-frame BVH: 204 000 page faults and 6.1 s become
// 8 000 and 4.3 s.
void RestartWithHugePageHeap(char** argv);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_HUGE_PAGE_HEAP_H_
