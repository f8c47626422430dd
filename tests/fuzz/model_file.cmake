ep_fuzzer(fuzz_model_file fuzz_model_file.cpp LIBS ep_runtime)
