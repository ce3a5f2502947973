include(GoogleTest)

# One GoogleTest executable per library target, each test file a part of it.
function(hexforge_test_suite name dir)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(${name} ${sources})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    HEXFORGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    HEXFORGE_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
    HEXFORGE_BINARY="$<TARGET_FILE:hexforge>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${dir})
endfunction()

# geometry tests may use CGAL directly to build exact references (e.g. Side_of_triangle_mesh).
hexforge_test_suite(test_geometry geometry hexforge_geometry CGAL::CGAL)
hexforge_test_suite(test_core core hexforge_core)
hexforge_test_suite(test_solvers solvers hexforge_solvers Ceres::ceres)
hexforge_test_suite(test_pipeline pipeline hexforge_pipeline)
if(TARGET test_pipeline)
  add_dependencies(test_pipeline hexforge)
endif()

# Every scenario folder is an end-to-end test (labels from the scenario file decide "slow").
file(GLOB scenario_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenarios/*/scenario.json)
foreach(f ${scenario_files})
  get_filename_component(dir ${f} DIRECTORY)
  get_filename_component(sname ${dir} NAME)
  file(READ ${f} content)
  set(label scenario)
  if(content MATCHES "\"slow\"[ \t\r\n]*:[ \t\r\n]*true")
    list(APPEND label slow)
  endif()
  if(content MATCHES "\"known_gap\"")
    list(APPEND label known-gap)
  endif()
  add_test(NAME scenario.${sname}
           COMMAND hexforge run ${dir} --quiet --out-dir ${CMAKE_BINARY_DIR}/scenario-out/${sname})
  set_tests_properties(scenario.${sname} PROPERTIES LABELS "${label}" TIMEOUT 600)
endforeach()

# The HTML report opened in a real headless browser (Debian's chromium): every image loads, the page
# is not blank (scripts/hexforge.sh test installs chromium). Label browser.
add_test(NAME browser.regress_report
         COMMAND bash -c "set -e; d=$(mktemp -d); mkdir -p $d/s; cp -r ${PROJECT_SOURCE_DIR}/scenarios/box ${PROJECT_SOURCE_DIR}/scenarios/l_block ${PROJECT_SOURCE_DIR}/scenarios/bad_empty $d/s/; $<TARGET_FILE:hexforge> regress $d/s -q --html $d/report > /dev/null; bash ${PROJECT_SOURCE_DIR}/scripts/check_report_in_browser.sh $d/report; rm -rf $d")
set_tests_properties(browser.regress_report PROPERTIES LABELS "browser" TIMEOUT 300)
