include(GoogleTest)

# One test file per feature; each becomes its own executable registered with CTest. A test
# links the folder library it tests (by its name's prefix), so layering holds in tests too.
function(qsfv_add_test name)
  add_executable(${name} ${name}.cpp)
  if(name MATCHES "^domain_")
    set(lib qsfv_domain)
  elseif(name MATCHES "^gain_opt_")
    set(lib qsfv_gain_opt)
  elseif(name MATCHES "^report_")
    set(lib qsfv_reports)
  elseif(name MATCHES "^(registry|rotor_set)_")  # rotor_set: the shipped airframes (registry/rotor_sets.cpp)
    set(lib qsfv_registry)
  elseif(name MATCHES "^(car_model|pvtol_model|quadrotor_model|rotors|px4_allocation|sls_model|sls_pm_model|jet|gains|qsf_evaluator|qsf_structure|qsf_trace)_")
    set(lib qsfv_qsf)
  else()
    set(lib qsfv_verify)
  endif()
  target_link_libraries(${name} PRIVATE ${lib} GTest::gtest_main qsfv_warnings)
  if(name MATCHES "^(domain|report)_")
    target_link_libraries(${name} PRIVATE qsfv_verify)  # their inputs are verify runs (tests/test_util.hpp)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "QSFV_BUILD_DIR=${CMAKE_BINARY_DIR}")
endfunction()

file(GLOB QSFV_TEST_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(f ${QSFV_TEST_FILES})
  get_filename_component(name ${f} NAME_WE)
  qsfv_add_test(${name})
endforeach()

# The hostile-input suite writes damaged HDF5 files itself.
target_link_libraries(hostile_input_test PRIVATE hdf5::hdf5_cpp hdf5::hdf5)

# Every built-in scenario through verify, then report --check against the committed baseline.
add_test(NAME regression_builtin_scenarios
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/regression.sh $<TARGET_FILE:verify> $<TARGET_FILE:report>
          ${CMAKE_BINARY_DIR}/regression-report)
set_tests_properties(regression_builtin_scenarios PROPERTIES TIMEOUT 600)

# The layering check must see a planted violation (tests/layering_planted/models includes qsf/, verify/loop includes verify/run).
add_test(NAME layering_planted_violation_is_refused
  COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/layering_planted -P ${CMAKE_SOURCE_DIR}/cmake/CheckLayers.cmake)
set_tests_properties(layering_planted_violation_is_refused PROPERTIES
  PASS_REGULAR_EXPRESSION "models/planted.hpp includes qsf/ \\(models/ may include: core, models\\)")
add_test(NAME layering_planted_room_violation_is_refused
  COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/layering_planted -P ${CMAKE_SOURCE_DIR}/cmake/CheckLayers.cmake)
set_tests_properties(layering_planted_room_violation_is_refused PROPERTIES
  PASS_REGULAR_EXPRESSION "verify/loop/planted.hpp includes verify/run/ \\(verify/loop/ may include: core, models, qsf, registry, verify/robust")
add_test(NAME layering_of_the_sources_holds
  COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_SOURCE_DIR} -P ${CMAKE_SOURCE_DIR}/cmake/CheckLayers.cmake)

# Controller libraries that misbehave (tests/hostile_libs/hostile_controller.c), built for the
# hostile-input suite: build/tests/libhostile_<name>.so.
set(hostile_number 1)
foreach(h exit0_eval exit1_eval exit0_ctor racy chatty forker status_t0 nan_t0 slow_ctor hang_t0)
  add_library(hostile_${h} MODULE hostile_libs/hostile_controller.c)
  target_compile_definitions(hostile_${h} PRIVATE QSFV_HOSTILE=${hostile_number})
  target_include_directories(hostile_${h} PRIVATE ${CMAKE_SOURCE_DIR}/verify/include)
  target_link_libraries(hostile_${h} PRIVATE m)
  set_target_properties(hostile_${h} PROPERTIES PREFIX "lib" C_VISIBILITY_PRESET default)
  add_dependencies(hostile_library_test hostile_${h})
  math(EXPR hostile_number "${hostile_number} + 1")
endforeach()
# Stateful ones (ABI 2) whose reset fails or crashes: build/tests/libhostile_<name>.so.
set(hostile_number 1)
foreach(h reset_fail reset_crash)
  add_library(hostile_${h} MODULE hostile_libs/hostile_stateful.c)
  target_compile_definitions(hostile_${h} PRIVATE QSFV_HOSTILE=${hostile_number})
  target_include_directories(hostile_${h} PRIVATE ${CMAKE_SOURCE_DIR}/verify/include)
  target_link_libraries(hostile_${h} PRIVATE m)
  set_target_properties(hostile_${h} PROPERTIES PREFIX "lib" C_VISIBILITY_PRESET default)
  add_dependencies(verify_external_stateful_test hostile_${h})
  math(EXPR hostile_number "${hostile_number} + 1")
endforeach()
