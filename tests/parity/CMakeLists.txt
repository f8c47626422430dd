# End-to-end parity with the PyTorch reference (tools/reference) on real views of ../shared/data:
# a fixture writes a tiny random checkpoint, its model file and the reference's dumps; the gtest
# binary runs the networks on the device and compares level by level.
set(EP_PARITY_DIR ${CMAKE_CURRENT_BINARY_DIR}/detection_fixture)
add_test(NAME parity_detection_fixture
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/make_detection_fixture.py --out ${EP_PARITY_DIR})
set_tests_properties(parity_detection_fixture PROPERTIES FIXTURES_SETUP detection_fixture SKIP_RETURN_CODE 77
                     TIMEOUT 600 ENVIRONMENT "OMP_NUM_THREADS=1")

add_executable(test_detection_parity test_detection_parity.cpp npy_rows.cpp model_fixture.cpp fused_levels.cpp)
target_link_libraries(test_detection_parity PRIVATE ep_test_support ep_alloc_accounting GTest::gtest_main)
add_test(NAME parity_detection COMMAND test_detection_parity)
set_tests_properties(parity_detection PROPERTIES FIXTURES_REQUIRED detection_fixture TIMEOUT 900
  ENVIRONMENT "EP_VK_DEVICE=llvmpipe;EP_VK_VALIDATION=1;EP_SOURCE_DIR=${CMAKE_SOURCE_DIR};EP_PARITY_DIR=${EP_PARITY_DIR}")

# The whole `embodied run` (depth -> points, both encoders, fusion, head, NMS) against the
# reference's answers: multi-view, and continuous with a 2-view window (evictions included).
add_test(NAME parity_embodied_run
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_detection_run.py $<TARGET_FILE:embodied> ${EP_PARITY_DIR})
set_tests_properties(parity_embodied_run PROPERTIES FIXTURES_REQUIRED detection_fixture TIMEOUT 900 SKIP_RETURN_CODE 77
  ENVIRONMENT "EP_VK_DEVICE=llvmpipe")

# Grounding: a tiny random grounding checkpoint with the RoBERTa vocabulary, the reference's
# answers and dumps for a few prompts on real views; the gtest compares the neck, the text
# encoder and the decoder stage by stage and checks that prompts allocate nothing; the script
# compares `embodied run --task ground` with the reference's answers.
set(EP_GROUNDING_DIR ${CMAKE_CURRENT_BINARY_DIR}/grounding_fixture)
add_test(NAME parity_grounding_fixture
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/make_grounding_fixture.py --out ${EP_GROUNDING_DIR})
set_tests_properties(parity_grounding_fixture PROPERTIES FIXTURES_SETUP grounding_fixture SKIP_RETURN_CODE 77
                     TIMEOUT 600 ENVIRONMENT "OMP_NUM_THREADS=1")

add_executable(test_grounding_parity test_grounding_parity.cpp npy_rows.cpp model_fixture.cpp fused_levels.cpp)
target_link_libraries(test_grounding_parity PRIVATE ep_test_support ep_alloc_accounting GTest::gtest_main)
add_test(NAME parity_grounding COMMAND test_grounding_parity)
set_tests_properties(parity_grounding PROPERTIES FIXTURES_REQUIRED grounding_fixture TIMEOUT 900
  ENVIRONMENT "EP_VK_DEVICE=llvmpipe;EP_VK_VALIDATION=1;EP_SOURCE_DIR=${CMAKE_SOURCE_DIR};EP_GROUNDING_DIR=${EP_GROUNDING_DIR}")

add_test(NAME parity_embodied_ground
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_grounding_run.py $<TARGET_FILE:embodied> ${EP_GROUNDING_DIR})
set_tests_properties(parity_embodied_ground PROPERTIES FIXTURES_REQUIRED grounding_fixture TIMEOUT 900 SKIP_RETURN_CODE 77
  ENVIRONMENT "EP_VK_DEVICE=llvmpipe")

# Occupancy: a tiny random checkpoint, its model file and the reference's dumps (multi-view on
# 3 views, continuous on 5 with a 2-view image window), then the layers on the device and the
# whole `embodied run --task occupancy` against them.
set(EP_OCC_PARITY_DIR ${CMAKE_CURRENT_BINARY_DIR}/occupancy_fixture)
add_test(NAME parity_occupancy_fixture
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/make_occupancy_fixture.py --out ${EP_OCC_PARITY_DIR})
set_tests_properties(parity_occupancy_fixture PROPERTIES FIXTURES_SETUP occupancy_fixture SKIP_RETURN_CODE 77
                     TIMEOUT 900 ENVIRONMENT "OMP_NUM_THREADS=1")

add_executable(test_occupancy_parity test_occupancy_parity.cpp npy_rows.cpp model_fixture.cpp)
target_link_libraries(test_occupancy_parity PRIVATE ep_test_support ep_alloc_accounting GTest::gtest_main)
add_test(NAME parity_occupancy COMMAND test_occupancy_parity)
set_tests_properties(parity_occupancy PROPERTIES FIXTURES_REQUIRED occupancy_fixture TIMEOUT 900
  ENVIRONMENT "EP_VK_DEVICE=llvmpipe;EP_VK_VALIDATION=1;EP_SOURCE_DIR=${CMAKE_SOURCE_DIR};EP_PARITY_DIR=${EP_OCC_PARITY_DIR}")

add_test(NAME parity_occupancy_run
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_occupancy_run.py $<TARGET_FILE:embodied> ${EP_OCC_PARITY_DIR})
set_tests_properties(parity_occupancy_run PROPERTIES FIXTURES_REQUIRED occupancy_fixture TIMEOUT 900 SKIP_RETURN_CODE 77
  ENVIRONMENT "EP_VK_DEVICE=llvmpipe")

# Many frames through the whole occupancy predictor at micro widths on generated views (no data
# set needed): no allocation after start-up over 100+ frames; incremental against recomputed.
set(EP_OCC_MICRO_DIR ${CMAKE_CURRENT_BINARY_DIR}/occupancy_micro)
add_test(NAME occupancy_micro_fixture
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/make_occupancy_micro.py --out ${EP_OCC_MICRO_DIR})
set_tests_properties(occupancy_micro_fixture PROPERTIES FIXTURES_SETUP occupancy_micro TIMEOUT 300
                     ENVIRONMENT "OMP_NUM_THREADS=1")
add_executable(test_occupancy_frames test_occupancy_frames.cpp)
target_link_libraries(test_occupancy_frames PRIVATE ep_test_support ep_alloc_accounting GTest::gtest_main)
foreach(t ContinuousFramesAfterStartUpAllocateNothing IncrementalVolumeAnswersAsRecomputedOverWrapArounds)
  add_test(NAME OccupancyFrames.${t} COMMAND test_occupancy_frames --gtest_filter=OccupancyFrames.${t})
  set_tests_properties(OccupancyFrames.${t} PROPERTIES FIXTURES_REQUIRED occupancy_micro TIMEOUT 600
    ENVIRONMENT "EP_VK_DEVICE=llvmpipe;EP_VK_VALIDATION=1;EP_OCC_MICRO_DIR=${EP_OCC_MICRO_DIR}")
endforeach()

# The dry-run planning mode: the official model's memory plan without allocating it (fp32, fp16
# storage), and a small model's plan against what its predictor really allocates.
add_test(NAME occupancy_plan
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_occupancy_plan.py $<TARGET_FILE:embodied>
                 ${EP_OCC_MICRO_DIR}/micro_occ.epm)
set_tests_properties(occupancy_plan PROPERTIES FIXTURES_REQUIRED occupancy_micro TIMEOUT 300
  ENVIRONMENT "EP_VK_DEVICE=llvmpipe")

# Every test here is labelled `parity`. A gtest that skips (its fixture or data is missing) is
# reported as skipped, not as passed; CI fails when any parity test did not run
# (.ci/check_parity_ran.py after the suite, on CTest's JUnit report).
get_property(EP_PARITY_TESTS DIRECTORY PROPERTY TESTS)
set_tests_properties(${EP_PARITY_TESTS} PROPERTIES LABELS parity)
set_tests_properties(parity_detection parity_grounding parity_occupancy OccupancyFrames.ContinuousFramesAfterStartUpAllocateNothing
                     OccupancyFrames.IncrementalVolumeAnswersAsRecomputedOverWrapArounds
                     PROPERTIES SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
