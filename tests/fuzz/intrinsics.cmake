ep_fuzzer(fuzz_intrinsics fuzz_intrinsics.cpp LIBS ep_drivers)
