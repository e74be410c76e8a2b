cmake_minimum_required(VERSION 3.20)
project(uhpc_consumer C)
find_package(uhpc REQUIRED)
message(STATUS "uhpc_VERSION ${uhpc_VERSION} uhpc_SHARED_LIBS ${uhpc_SHARED_LIBS}")
# uhpc::solver: the shared library when installed, else the static one
add_executable(consumer consumer.c)
target_link_libraries(consumer PRIVATE uhpc::solver)
add_executable(consumer_static consumer.c)
target_link_libraries(consumer_static PRIVATE uhpc::solver_static)
