# Tests that cross parts (SIL/HIL equivalence, bus tests). Unit tests sit beside their code.
