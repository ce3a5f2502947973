# libFuzzer targets, one per reader family (clang only; AddressSanitizer and UBSan on):
#   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DHEXFORGE_FUZZ=ON
#   cmake --build build-fuzz --target fuzz_surface fuzz_hex_mesh
# scripts/fuzz.sh does that and runs each from its seed corpus (fuzz/corpus/<target>) for a bounded time.
if(NOT HEXFORGE_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "HEXFORGE_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
set(HEXFORGE_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)

# The readers are compiled into each target on their own: no CGAL, OpenVDB or Ceres needed.
add_executable(fuzz_surface fuzz_surface.cpp
  ${PROJECT_SOURCE_DIR}/geometry/surface_io.cpp ${PROJECT_SOURCE_DIR}/geometry/surface_read_stl.cpp
  ${PROJECT_SOURCE_DIR}/geometry/surface_read_obj.cpp ${PROJECT_SOURCE_DIR}/geometry/surface_read_off.cpp
  ${PROJECT_SOURCE_DIR}/geometry/surface_read_ply.cpp ${PROJECT_SOURCE_DIR}/geometry/surface_polygons.cpp)
file(GLOB HEXFORGE_FUZZ_MESH_IO CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/mesh_io*.cpp)
add_executable(fuzz_hex_mesh fuzz_hex_mesh.cpp ${HEXFORGE_FUZZ_MESH_IO}
  ${PROJECT_SOURCE_DIR}/src/mesh_topology.cpp ${PROJECT_SOURCE_DIR}/src/quality.cpp)
foreach(t fuzz_surface fuzz_hex_mesh)
  target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${t} PRIVATE Eigen3::Eigen)
  target_compile_options(${t} PRIVATE ${HEXFORGE_FUZZ_FLAGS})
  target_link_options(${t} PRIVATE ${HEXFORGE_FUZZ_FLAGS})
endforeach()
