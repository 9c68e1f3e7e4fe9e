# Throughput benchmark: particle-steps per second of the step pipeline on dense Hertz packings
# (the peer scene, benchmarks/data/, and cuts/tilings of it). The data file is chosen at run
# time with --data; the default below is only where it usually lies.
add_executable(throughput throughput.cpp)
target_link_libraries(throughput PRIVATE drydem_host)
target_compile_definitions(throughput PRIVATE
  DRYDEM_DEFAULT_DATA="${PROJECT_SOURCE_DIR}/benchmarks/data/dense-hertz-20k.csv")
set_target_properties(throughput PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/benchmarks")
