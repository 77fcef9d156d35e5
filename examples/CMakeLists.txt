# Example external controllers (README "External controllers"), each a shared library with the
# C ABI of qsfv/external_controller.h; the faulty ones carry a planted defect that verify must find.
add_library(car_closed_form_example MODULE car_closed_form_example.c)
add_library(car_sign_error_faulty_example MODULE car_closed_form_example.c)
target_compile_definitions(car_sign_error_faulty_example PRIVATE QSFV_PLANT_SIGN_ERROR=1)
set(fault_number 1)
foreach(fault crash hang nan status)
  add_library(car_${fault}_faulty_example MODULE car_closed_form_example.c)
  target_compile_definitions(car_${fault}_faulty_example PRIVATE QSFV_FAULT=${fault_number})
  list(APPEND fault_examples car_${fault}_faulty_example)
  math(EXPR fault_number "${fault_number} + 1")
endforeach()
add_library(car_integral_example MODULE car_integral_example.c)  # ABI 2: state in a context
add_library(car_stale_reset_faulty_example MODULE car_integral_example.c)
target_compile_definitions(car_stale_reset_faulty_example PRIVATE QSFV_PLANT_STALE_RESET=1)
add_library(sls_stale_gains_faulty_example MODULE sls_stale_gains_faulty_example.cpp)
target_link_libraries(sls_stale_gains_faulty_example PRIVATE qsfv_registry qsfv_warnings)
foreach(t car_closed_form_example car_sign_error_faulty_example ${fault_examples} sls_stale_gains_faulty_example
          car_integral_example car_stale_reset_faulty_example)
  target_include_directories(${t} PRIVATE ${CMAKE_SOURCE_DIR}/verify/include)
  target_link_libraries(${t} PRIVATE m)
  set_target_properties(${t} PROPERTIES PREFIX "lib" C_VISIBILITY_PRESET default)
endforeach()
