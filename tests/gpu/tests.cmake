include(${CMAKE_CURRENT_LIST_DIR}/imaging.cmake)
