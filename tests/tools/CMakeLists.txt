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
