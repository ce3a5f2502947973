# Benchmarks: not part of the default build or the test suite. `cmake --build build --target bench`
# builds them; each bench_<name> prints a table (see README "Benchmarks").
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_custom_target(bench)
foreach(src ${bench_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(bench_${name} EXCLUDE_FROM_ALL ${src})
  target_link_libraries(bench_${name} PRIVATE hexforge_pipeline)
  target_compile_definitions(bench_${name} PRIVATE
    HEXFORGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" HEXFORGE_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  add_dependencies(bench bench_${name})
endforeach()
