if(UHPC_HAVE_CUDA)
  uhpc_unit_test(test_gpu_imaging SOURCES ${CMAKE_SOURCE_DIR}/tests/gpu/test_gpu_imaging.c
                 LIBS uhpc_imaging LABELS gpu)
  set_tests_properties(test_gpu_imaging PROPERTIES SKIP_RETURN_CODE 77)
endif()
