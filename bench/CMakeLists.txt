include(${CMAKE_CURRENT_SOURCE_DIR}/gpu.cmake)
