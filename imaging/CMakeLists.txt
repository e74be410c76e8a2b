# uhpc imaging: BSE-SEM segmentation (paper Section 3.2) -> uhpc segment
pkg_check_modules(FFTW3F REQUIRED IMPORTED_TARGET fftw3f)
find_library(FFTW3F_THREADS_LIB fftw3f_threads REQUIRED)
if(NOT CAIRO_FOUND)
  message(FATAL_ERROR "cairo not found (Debian package libcairo2-dev)")
endif()
if(NOT OpenMP_C_FOUND)
  message(FATAL_ERROR "OpenMP for C not found (gcc's libgomp)")
endif()
find_path(STB_IMAGE_INCLUDE stb/stb_image.h REQUIRED)
find_package(ZLIB REQUIRED) # labels.tif strips are deflated in parallel (image_io.c)
find_package(JPEG REQUIRED) # JPEG input (Debian package libjpeg-dev)

add_library(uhpc_imaging STATIC image_io.c stb_image_impl.c nlm.c bandpass.c kmeans.c
                                particles.c segment.c render.c synthetic.c)
target_include_directories(uhpc_imaging PRIVATE ${STB_IMAGE_INCLUDE})
target_link_libraries(uhpc_imaging PUBLIC uhpc_core ${FFTW3F_THREADS_LIB} PkgConfig::FFTW3F
                      PkgConfig::CAIRO PkgConfig::GSL TIFF::TIFF PNG::PNG JPEG::JPEG ZLIB::ZLIB OpenMP::OpenMP_C m)
# IPOL weights call expf in the inner loop: no errno so that it vectorises (libmvec)
set_source_files_properties(nlm.c PROPERTIES COMPILE_OPTIONS "-fno-math-errno")

set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_SOURCES ${CMAKE_SOURCE_DIR}/tools/cmd_segment.c)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_LIBS uhpc_imaging)

# CUDA versions of NLM and band-pass; cuFFT is linked dynamically (the GPU machine has
# the CUDA toolkit's libcufft), without CUDA the stub refuses --device gpu.
if(UHPC_HAVE_CUDA)
  target_sources(uhpc_imaging PRIVATE cuda/imaging_gpu.cu)
  target_link_libraries(uhpc_imaging PUBLIC CUDA::cufft CUDA::cudart_static)
else()
  target_sources(uhpc_imaging PRIVATE gpu_stub.c)
endif()

# uhpc stitch: tile grids into one mosaic (FIJI Grid/Collection stitching, ref. [28])
target_sources(uhpc_imaging PRIVATE stitch_layout.c stitch_register.c stitch_place.c stitch_fuse.c
                                    stitch_output.c)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_SOURCES ${CMAKE_SOURCE_DIR}/tools/cmd_stitch.c)
