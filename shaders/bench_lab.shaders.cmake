# Micro-benchmarks of bench/bench_matmul.cpp: the lavapipe FMA peak and the cost of loads.
ep_shader(NAME bench_fma_peak SOURCE bench_lab.comp DEFINES FMA_PEAK ACC=3)
ep_shader(NAME bench_fma_peak4 SOURCE bench_lab.comp DEFINES FMA_PEAK ACC=4)
ep_shader(NAME bench_fma_peak2 SOURCE bench_lab.comp DEFINES FMA_PEAK ACC=2)
ep_shader(NAME bench_load SOURCE bench_lab.comp)
ep_shader(NAME bench_load_straight_uniform SOURCE bench_lab.comp DEFINES STRAIGHT PER_LANE=0)
ep_shader(NAME bench_load_straight_per_lane SOURCE bench_lab.comp DEFINES STRAIGHT PER_LANE=1)
ep_shader(NAME bench_load_straight_group SOURCE bench_lab.comp DEFINES STRAIGHT PER_LANE=2)
