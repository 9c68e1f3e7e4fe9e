# Throughput benchmark: particle-steps per second of the step pipeline on dense Hertz packings
# (the peer scene, benchmarks/data/, and cuts/tilings of it). The data file is chosen at run
# time with --data; the default below is only where it usually lies.
add_executable(throughput throughput.cpp)
target_link_libraries(throughput PRIVATE drydem_host)
target_compile_definitions(throughput PRIVATE
  DRYDEM_DEFAULT_DATA="${PROJECT_SOURCE_DIR}/benchmarks/data/dense-hertz-20k.csv")
set_target_properties(throughput PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/benchmarks")

# Memory benchmark: one thread's sequential read rate and dependent-load time against the
# footprint, in the store's kind of memory (what throughput's cost against N rests on).
add_executable(memory memory.cpp)
target_link_libraries(memory PRIVATE drydem_host)
set_target_properties(memory PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/benchmarks")
