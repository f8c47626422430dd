ep_fuzzer(fuzz_trajectory fuzz_trajectory.cpp LIBS ep_drivers)
