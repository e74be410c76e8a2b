# bench_segment: the uhpc segment pipeline on a synthetic 8000 x 8000 image, optionally side by side
# with OpenCV's fastNlMeansDenoising. OpenCV is only for this benchmark (not in deps-debian.txt):
# bench/run_bench_segment.sh installs libopencv-photo-dev and configures -DUHPC_BENCH_OPENCV=ON.
if(TARGET uhpc_imaging)
  option(UHPC_BENCH_OPENCV "Build bench_segment with the OpenCV NLM comparison" OFF)
  add_executable(bench_segment ${CMAKE_CURRENT_SOURCE_DIR}/bench_segment.c)
  target_link_libraries(bench_segment PRIVATE uhpc_imaging uhpc_core)
  if(UHPC_BENCH_OPENCV)
    # libopencv-photo-dev ships headers and libraries but no CMake config (that is in the much
    # larger libopencv-dev), so locate them directly
    find_path(OPENCV_PHOTO_INCLUDE opencv2/photo.hpp PATH_SUFFIXES opencv4 REQUIRED)
    find_library(OPENCV_PHOTO_LIB opencv_photo REQUIRED)
    find_library(OPENCV_CORE_LIB opencv_core REQUIRED)
    target_sources(bench_segment PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/opencv_nlm.cpp)
    target_include_directories(bench_segment PRIVATE ${OPENCV_PHOTO_INCLUDE})
    target_link_libraries(bench_segment PRIVATE ${OPENCV_PHOTO_LIB} ${OPENCV_CORE_LIB})
    target_compile_definitions(bench_segment PRIVATE UHPC_BENCH_OPENCV)
  endif()
endif()
