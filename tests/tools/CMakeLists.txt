# Python tools of tools/: run with Debian's python3.
add_test(NAME tools_embodiedscan_to_manifest COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_embodiedscan_to_manifest.py)
# The embodied tool's footprint benchmark: `embodied bench --frames 3 --json` at tiny widths
# (the generated default model in a cache inside the build tree, the synthetic room at 160x120).
add_test(NAME embodied_bench_json
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_json.py $<TARGET_FILE:embodied>
                 --frames 3 --json --cache-dir ${CMAKE_CURRENT_BINARY_DIR}/cache
                 --source synthetic:?width=160&height=120 --points 2000 --voxels 60000)
set_tests_properties(embodied_bench_json PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77
  ENVIRONMENT "EP_VK_DEVICE=llvmpipe;EP_SOURCE_DIR=${CMAKE_SOURCE_DIR}")

# --reference: the PyTorch reference on the same frames, side by side in the report.
add_test(NAME embodied_bench_reference
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_json.py $<TARGET_FILE:embodied>
                 --frames 3 --json --reference --reference-threads 1 --cache-dir ${CMAKE_CURRENT_BINARY_DIR}/cache_reference
                 --source synthetic:?width=160&height=120)
set_tests_properties(embodied_bench_reference PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77
  ENVIRONMENT "EP_VK_DEVICE=llvmpipe;EP_SOURCE_DIR=${CMAKE_SOURCE_DIR}")

# --task occupancy and --task ground beside their references on the tiny models of the
# ep_tiny_models fixture (tests/model: the .epm and the .pth it was converted from): the same
# grid at the last answer; each prompt's ids, top box and score.
set(EP_BENCH_TINY_MODELS ${CMAKE_BINARY_DIR}/tests/model/tiny)
add_test(NAME embodied_bench_occupancy_reference
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_json.py $<TARGET_FILE:embodied>
                 --task occupancy --model ${EP_BENCH_TINY_MODELS}/occupancy.epm --frames 3 --json --reference
                 --reference-threads 1 --source synthetic:?width=160&height=120)
add_test(NAME embodied_bench_ground_reference
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_json.py $<TARGET_FILE:embodied>
                 --task ground --model ${EP_BENCH_TINY_MODELS}/grounding.epm --frames 3 --json --reference
                 --reference-threads 1 --source synthetic:?width=160&height=120
                 --prompt "find the chair" --prompt "the table near the window")
# --fp16-weights: the neck's weights as halves (fewer weight bytes than the same run in fp32).
add_test(NAME embodied_bench_occupancy_fp16
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_json.py $<TARGET_FILE:embodied>
                 --task occupancy --model ${EP_BENCH_TINY_MODELS}/occupancy.epm --frames 3 --json --fp16-weights
                 --source synthetic:?width=160&height=120)
set_tests_properties(embodied_bench_occupancy_reference embodied_bench_ground_reference embodied_bench_occupancy_fp16 PROPERTIES
  FIXTURES_REQUIRED ep_tiny_models TIMEOUT 600 SKIP_RETURN_CODE 77
  ENVIRONMENT "EP_VK_DEVICE=llvmpipe;EP_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
