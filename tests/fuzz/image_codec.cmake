ep_fuzzer(fuzz_image_codec fuzz_image_codec.cpp LIBS ep_io)
