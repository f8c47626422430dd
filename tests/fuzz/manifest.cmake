ep_fuzzer(fuzz_manifest fuzz_manifest.cpp LIBS ep_drivers)
