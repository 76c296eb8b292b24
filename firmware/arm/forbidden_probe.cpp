// Deliberately bad firmware code: heap and exceptions. Compiled (with -fexceptions) only to prove
// that the symbol check of firmware_size.py finds these references; never linked into anything.
#include <cstdlib>
#include <new>

int* forbidden_probe(int n) {
  int* p = new int[static_cast<unsigned>(n)];
  void* q = std::malloc(16);
  if (q == nullptr) throw n;
  std::free(q);
  return p;
}
