# End-to-end parity with the PyTorch reference (tools/reference) on real views of ../shared/data:
# a fixture writes a tiny random checkpoint, its model file and the reference's dumps; the gtest
# binary runs the networks on the device and compares level by level.
# One model stage's parity: parity_<stage>_fixture runs make_<stage>_fixture.py into
# <stage>_fixture/ (FIXTURES_SETUP <stage>_fixture), parity_<stage> runs the gtest
# test_<stage>_parity (the fixture's folder in the environment variable DIR_ENV), and RUN_TEST
# runs check_<stage>_run.py on the whole `embodied run` against the reference's answers.
function(ep_parity_fixture stage)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "" "FIXTURE_TIMEOUT;DIR_ENV;RUN_TEST" "SOURCES")
  set(dir ${CMAKE_CURRENT_BINARY_DIR}/${stage}_fixture)
  add_test(NAME parity_${stage}_fixture
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/make_${stage}_fixture.py --out ${dir})
  set_tests_properties(parity_${stage}_fixture PROPERTIES FIXTURES_SETUP ${stage}_fixture SKIP_RETURN_CODE 77
                       TIMEOUT ${ARG_FIXTURE_TIMEOUT} ENVIRONMENT "OMP_NUM_THREADS=1")

  add_executable(test_${stage}_parity test_${stage}_parity.cpp ${ARG_SOURCES})
  target_link_libraries(test_${stage}_parity PRIVATE ep_test_support ep_alloc_accounting GTest::gtest_main)
  add_test(NAME parity_${stage} COMMAND test_${stage}_parity)
  set_tests_properties(parity_${stage} PROPERTIES FIXTURES_REQUIRED ${stage}_fixture TIMEOUT 900
    ENVIRONMENT "EP_VK_DEVICE=llvmpipe;EP_VK_VALIDATION=1;EP_SOURCE_DIR=${CMAKE_SOURCE_DIR};${ARG_DIR_ENV}=${dir}")

  add_test(NAME ${ARG_RUN_TEST}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_${stage}_run.py $<TARGET_FILE:embodied> ${dir})
  set_tests_properties(${ARG_RUN_TEST} PROPERTIES FIXTURES_REQUIRED ${stage}_fixture TIMEOUT 900 SKIP_RETURN_CODE 77
    ENVIRONMENT "EP_VK_DEVICE=llvmpipe")
endfunction()

# Detection; parity_embodied_run is the whole `embodied run` (depth -> points, both encoders,
# fusion, head, NMS) against the reference's answers: multi-view, and continuous with a 2-view
# window (evictions included).
ep_parity_fixture(detection FIXTURE_TIMEOUT 600 DIR_ENV EP_PARITY_DIR RUN_TEST parity_embodied_run
                  SOURCES npy_rows.cpp model_fixture.cpp fused_levels.cpp)

# Grounding: a tiny random grounding checkpoint with the RoBERTa vocabulary, the reference's
# answers and dumps for a few prompts on real views; the gtest compares the neck, the text
# encoder and the decoder stage by stage and checks that prompts allocate nothing; the script
# compares `embodied run --task ground` with the reference's answers.
ep_parity_fixture(grounding FIXTURE_TIMEOUT 600 DIR_ENV EP_GROUNDING_DIR RUN_TEST parity_embodied_ground
                  SOURCES npy_rows.cpp model_fixture.cpp fused_levels.cpp)

# Occupancy: a tiny random checkpoint, its model file and the reference's dumps (multi-view on
# 3 views, continuous on 5 with a 2-view image window), then the layers on the device and the
# whole `embodied run --task occupancy` against them.
ep_parity_fixture(occupancy FIXTURE_TIMEOUT 900 DIR_ENV EP_PARITY_DIR RUN_TEST parity_occupancy_run
                  SOURCES npy_rows.cpp model_fixture.cpp)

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
