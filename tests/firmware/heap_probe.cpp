// heap_probe.cpp — an image that allocates, so that the symbol check (check_symbols.cmake) can be
// shown to fire: malloc/free and operator new/delete are linked in.
#include <cstdlib>
#include <new>

#include "semihosting.hpp"

// What an allocating image must add to link under mps2_an500.ld: a heap start for newlib's sbrk
// (libnosys) and the DSO handle of libstdc++'s static destructors.
extern "C" {
char end[4096];
void* __dso_handle = nullptr;
}

extern "C" int firmware_main() {
  volatile int* p = static_cast<int*>(std::malloc(sizeof(int)));
  std::free(const_cast<int*>(p));
  int* q = new (std::nothrow) int(1);
  delete q;
  return 0;
}
