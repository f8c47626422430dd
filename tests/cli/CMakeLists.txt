# The embodied tool end to end: answers for every frame of real and generated sources, the
# documented JSON keys, and clear failures on bad arguments.
set(EP_TINY_MODEL_DIR ${CMAKE_CURRENT_BINARY_DIR}/tiny_model)
set(EP_TINY_MODEL ${EP_TINY_MODEL_DIR}/tiny-detection.epm)
add_test(NAME cli_tiny_model COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/make_tiny_model.py ${EP_TINY_MODEL_DIR})
set_tests_properties(cli_tiny_model PROPERTIES FIXTURES_SETUP tiny_model TIMEOUT 300)

set(EP_DATA ${CMAKE_SOURCE_DIR}/../shared/data)
function(ep_cli_run name source answers)
  add_test(NAME cli_run_${name}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_run.py $<TARGET_FILE:embodied> ${EP_TINY_MODEL}
                   ${source} ${answers} ${ARGN})
  set_tests_properties(cli_run_${name} PROPERTIES FIXTURES_REQUIRED tiny_model TIMEOUT 600 SKIP_RETURN_CODE 77
                       ENVIRONMENT "EP_VK_DEVICE=llvmpipe")
endfunction()
ep_cli_run(synthetic "synthetic:?frames=4&width=160&height=120" 4)
ep_cli_run(synthetic_multiview "synthetic:?frames=3&width=160&height=120" 1 --mode multiview)
ep_cli_run(sun3d frames:${EP_DATA}/sun3d-mit_76_studyroom 5)
ep_cli_run(redkitchen frames:${EP_DATA}/7scenes-redkitchen 100)
ep_cli_run(redkitchen_every frames:${EP_DATA}/7scenes-redkitchen 4 --every 25)
ep_cli_run(redkitchen_up frames:${EP_DATA}/7scenes-redkitchen 2 --max-frames 2 --up -y)
ep_cli_run(redkitchen_axis_align frames:${EP_DATA}/7scenes-redkitchen 2 --max-frames 2 --axis-align identity)

# The other recorded layouts, written from the first 25 redkitchen frames: every frame answered.
set(EP_LAYOUTS ${CMAKE_CURRENT_BINARY_DIR}/layouts)
add_test(NAME cli_layouts COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/write_layouts.py
                                  ${EP_DATA}/7scenes-redkitchen ${EP_LAYOUTS} 25)
set_tests_properties(cli_layouts PROPERTIES FIXTURES_SETUP layouts TIMEOUT 120)
foreach(layout tum scannet demo)
  ep_cli_run(${layout} ${layout}:${EP_LAYOUTS}/${layout} 25)
  set_property(TEST cli_run_${layout} APPEND PROPERTY FIXTURES_REQUIRED layouts)
endforeach()

# Bad input: a one-line reason on stderr and a non-zero exit.
add_test(NAME cli_run_refuses_missing_model COMMAND embodied run --model /nonexistent.epm --source synthetic:)
set_tests_properties(cli_run_refuses_missing_model PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli_run_refuses_bad_source COMMAND embodied run --model ${EP_TINY_MODEL} --source nonsense:xyz)
set_tests_properties(cli_run_refuses_bad_source PROPERTIES WILL_FAIL TRUE FIXTURES_REQUIRED tiny_model)
add_test(NAME cli_run_refuses_bad_mode COMMAND embodied run --model ${EP_TINY_MODEL} --mode sideways)
set_tests_properties(cli_run_refuses_bad_mode PROPERTIES WILL_FAIL TRUE FIXTURES_REQUIRED tiny_model)
add_test(NAME cli_run_refuses_up_with_axis_align
         COMMAND embodied run --model ${EP_TINY_MODEL} --source synthetic: --up z --axis-align identity)
set_tests_properties(cli_run_refuses_up_with_axis_align PROPERTIES FIXTURES_REQUIRED tiny_model
                     PASS_REGULAR_EXPRESSION "both say how the scene is aligned")

# SIGINT and SIGTERM: a clean stop with the JSON lines, overlays and PLY files all complete.
add_test(NAME cli_run_stops_cleanly_on_signals
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_shutdown.py $<TARGET_FILE:embodied> ${EP_TINY_MODEL})
set_tests_properties(cli_run_stops_cleanly_on_signals PROPERTIES FIXTURES_REQUIRED tiny_model TIMEOUT 600
                     ENVIRONMENT "EP_VK_DEVICE=llvmpipe")

# --poses: matrices, a TUM file and a TUM stream on stdin replace the source's poses; a bad pose
# refuses its frame only.
add_test(NAME cli_run_pose_sources
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_poses.py $<TARGET_FILE:embodied> ${EP_TINY_MODEL}
                 ${EP_DATA}/7scenes-redkitchen ${EP_LAYOUTS}/tum)
set_tests_properties(cli_run_pose_sources PROPERTIES FIXTURES_REQUIRED "tiny_model;layouts" TIMEOUT 600
                     SKIP_RETURN_CODE 77 ENVIRONMENT "EP_VK_DEVICE=llvmpipe")

# --poses odometry on the consecutive redkitchen frames: the pose stage's latency, counters and
# world member in every answer, the trajectory against the sequence's own poses, and bench's
# "odometry" stage; the refusals of the pose options.
foreach(command run bench)
  add_test(NAME cli_${command}_odometry
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_odometry.py ${command} $<TARGET_FILE:embodied>
                   ${EP_TINY_MODEL} ${EP_DATA}/7scenes-redkitchen-seq)
  set_tests_properties(cli_${command}_odometry PROPERTIES FIXTURES_REQUIRED tiny_model TIMEOUT 600 SKIP_RETURN_CODE 77
                       ENVIRONMENT "EP_VK_DEVICE=llvmpipe")
endforeach()
add_test(NAME cli_run_refuses_odometry_with_source_alignment
         COMMAND embodied run --model ${EP_TINY_MODEL} --source synthetic: --poses odometry --axis-align source)
set_tests_properties(cli_run_refuses_odometry_with_source_alignment PROPERTIES FIXTURES_REQUIRED tiny_model
                     PASS_REGULAR_EXPRESSION "the odometry's world is the first camera's")
add_test(NAME cli_run_refuses_trajectory_and_answers_on_stdout
         COMMAND embodied run --model ${EP_TINY_MODEL} --source synthetic: --trajectory-out -)
set_tests_properties(cli_run_refuses_trajectory_and_answers_on_stdout PROPERTIES FIXTURES_REQUIRED tiny_model
                     PASS_REGULAR_EXPRESSION "would both go to stdout")
