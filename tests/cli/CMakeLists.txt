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

# Bad input: refused with the one-line reason on stderr and its exit status (2: the command line,
# 1: what it names could not be used).
function(ep_cli_refusal name status reason)
  add_test(NAME cli_${name}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_refusal.py ${status} ${reason}
                   $<TARGET_FILE:embodied> ${ARGN})
  set_tests_properties(cli_${name} PROPERTIES FIXTURES_REQUIRED tiny_model TIMEOUT 300
                       ENVIRONMENT "EP_VK_DEVICE=llvmpipe")
endfunction()
ep_cli_refusal(run_refuses_missing_model 1 "^embodied run: model: model '/nonexistent.epm': cannot open"
               run --model /nonexistent.epm --source synthetic:)
ep_cli_refusal(run_refuses_bad_source 1 "^embodied run: source: source 'nonsense:xyz': unknown scheme 'nonsense'"
               run --model ${EP_TINY_MODEL} --source nonsense:xyz)
ep_cli_refusal(run_refuses_bad_mode 2 "^embodied run: --mode: 'sideways' is not continuous or multiview$"
               run --model ${EP_TINY_MODEL} --mode sideways)
ep_cli_refusal(run_refuses_up_with_axis_align 2 "^embodied run: --axis-align and --up both say how the scene is aligned: give one$"
               run --model ${EP_TINY_MODEL} --source synthetic: --up z --axis-align identity)
ep_cli_refusal(run_refuses_zero_count 2 "^embodied run: --every: '0' is not a positive count$"
               run --model ${EP_TINY_MODEL} --every 0)
ep_cli_refusal(run_refuses_unknown_option 2 "^embodied run: The following argument was not expected: --bogus"
               run --model ${EP_TINY_MODEL} --bogus)
ep_cli_refusal(run_refuses_ground_without_prompt 2 "^embodied run: --task ground needs --prompt TEXT$"
               run --model ${EP_TINY_MODEL} --task ground)
ep_cli_refusal(run_refuses_no_model 2 "^embodied run: --model is required$" run --source synthetic:)
ep_cli_refusal(run_refuses_top_down_for_occupancy 2 "^embodied run: --top-down is for --task detect \\(occupancy: --png\\)$"
               run --model ${EP_TINY_MODEL} --task occupancy --top-down /tmp)
ep_cli_refusal(run_refuses_ply_for_ground 2 "^embodied run: --ply is for --task detect and --task occupancy$"
               run --model ${EP_TINY_MODEL} --task ground --prompt "the chair" --ply plys)
ep_cli_refusal(run_refuses_detector_options_for_occupancy 2 "^embodied run: --keep-pitch-roll and --max-boxes are for --task detect$"
               run --model ${EP_TINY_MODEL} --task occupancy --max-boxes 5)
ep_cli_refusal(run_refuses_top_k_for_detect 2 "^embodied run: --top-k is for --task ground$"
               run --model ${EP_TINY_MODEL} --top-k 3)
ep_cli_refusal(run_refuses_map_radius_in_multiview 2 "^embodied run: --map-radius and --full-recompute are for --mode continuous$"
               run --model ${EP_TINY_MODEL} --mode multiview --map-radius 3)
ep_cli_refusal(bench_refuses_both_recompute_flags 2 "^embodied bench: --full-recompute and --against-full-recompute: give one$"
               bench --full-recompute --against-full-recompute)
ep_cli_refusal(bench_refuses_frame_list 2 "^embodied bench: --recompute-at: 'x' is not a frame count"
               bench --recompute-at 3,x)
ep_cli_refusal(bench_refuses_unknown_task 2 "^embodied bench: --task: 'sideways' is not detect, occupancy or ground$"
               bench --task sideways)
ep_cli_refusal(bench_refuses_prompt_outside_ground 2 "^embodied bench: --prompt is for --task ground$"
               bench --prompt "find the chair")
ep_cli_refusal(bench_refuses_ground_without_prompt 2 "^embodied bench: --task ground needs --prompt TEXT$"
               bench --task ground)
ep_cli_refusal(bench_refuses_detector_options_for_occupancy 2 "^embodied bench: --recompute-at is for --task detect$"
               bench --task occupancy --recompute-at 3)
ep_cli_refusal(bench_refuses_map_radius_for_occupancy 2 "^embodied bench: --map-radius is for --task detect and --task ground"
               bench --task occupancy --map-radius 3)
ep_cli_refusal(inspect_refuses_no_model 2 "^embodied inspect: MODEL is required$" inspect)
ep_cli_refusal(inspect_refuses_bad_model 1 "^embodied inspect: invalid model file: " inspect /nonexistent.epm)

# --config FILE: the same answers as the equivalent flags, the command line wins, an unknown key
# (and other bad files) refused in one line.
add_test(NAME cli_run_config
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_config.py $<TARGET_FILE:embodied> ${EP_TINY_MODEL})
set_tests_properties(cli_run_config PROPERTIES FIXTURES_REQUIRED tiny_model TIMEOUT 600
                     ENVIRONMENT "EP_VK_DEVICE=llvmpipe")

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

# --out unix:PATH / tcp:HOST:PORT: two clients, one reading (every line, in order, as a file run
# writes them) and one stalled (cut off with a count); the loop never waits for either.
add_test(NAME cli_run_streams_to_clients
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_stream.py $<TARGET_FILE:embodied> ${EP_TINY_MODEL})
set_tests_properties(cli_run_streams_to_clients PROPERTIES FIXTURES_REQUIRED tiny_model TIMEOUT 600
                     ENVIRONMENT "EP_VK_DEVICE=llvmpipe")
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
ep_cli_refusal(run_refuses_odometry_with_source_alignment 1
               "^embodied run: --axis-align source with --poses odometry: the odometry's world is the first camera's"
               run --model ${EP_TINY_MODEL} --source synthetic: --poses odometry --axis-align source)
ep_cli_refusal(run_refuses_trajectory_and_answers_on_stdout 2
               "^embodied run: --trajectory-out - and the answers would both go to stdout: give --out FILE$"
               run --model ${EP_TINY_MODEL} --source synthetic: --trajectory-out -)
ep_cli_refusal(bench_refuses_recompute_with_odometry 2
               "^embodied bench: --recompute-at reads the source's own poses: --poses odometry would compare"
               bench --poses odometry --recompute-at 3)

# The incremental pipeline against the full recompute on real frames (the window wraps four
# times): every answer the same.
add_test(NAME cli_bench_incremental_equals_full_recompute_real
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_incremental_real.py $<TARGET_FILE:embodied>
                 ${EP_TINY_MODEL} ${EP_DATA}/7scenes-redkitchen)
set_tests_properties(cli_bench_incremental_equals_full_recompute_real PROPERTIES FIXTURES_REQUIRED tiny_model
                     TIMEOUT 1200 SKIP_RETURN_CODE 77 ENVIRONMENT "EP_VK_DEVICE=llvmpipe")

# A manifest's scene-level "points" in multi-view mode: on real views whose depth gives other
# points, detection, occupancy and grounding feed the network exactly the given points (the
# dumped input voxel set), and one point over the capacity is refused with its reason. The
# occupancy model is the micro one of tests/parity (fixture occupancy_micro).
add_test(NAME cli_run_multiview_scene_points
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_scene_points.py $<TARGET_FILE:embodied> ${EP_TINY_MODEL}
                 ${CMAKE_BINARY_DIR}/tests/parity/occupancy_micro/micro_occ.epm ${EP_DATA}/7scenes-redkitchen
                 ${EP_DATA}/roberta-base ${CMAKE_CURRENT_BINARY_DIR}/scene_points)
set_tests_properties(cli_run_multiview_scene_points PROPERTIES FIXTURES_REQUIRED "tiny_model;occupancy_micro" TIMEOUT 900
                     SKIP_RETURN_CODE 77 ENVIRONMENT "EP_VK_DEVICE=llvmpipe")
