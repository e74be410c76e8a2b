# CPU/GPU parity tests: built whenever CUDA is (so CI compiles them); skipped (77) without a device.
if(UHPC_HAVE_CUDA)
  uhpc_unit_test(test_gpu_parity SOURCES ${CMAKE_SOURCE_DIR}/tests/gpu/test_gpu_parity.c
                 LIBS uhpc_solver LABELS gpu)
  set_tests_properties(test_gpu_parity PROPERTIES SKIP_RETURN_CODE 77)
endif()
include(${CMAKE_CURRENT_LIST_DIR}/imaging.cmake)
