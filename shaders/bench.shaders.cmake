# Probes used by the benchmarks only.
ep_shader(NAME bench_fma_peak SOURCE ${CMAKE_SOURCE_DIR}/bench/fma_peak.comp)
