# geometry module: mesh checks and voxelization, packing and bonds, the uhpc pack CLI
uhpc_unit_test(test_geometry_mesh SOURCES ${CMAKE_SOURCE_DIR}/tests/geometry/test_mesh.c
               LIBS uhpc_geometry)
uhpc_cli_test(cli_pack geometry/cli_pack.sh)
uhpc_unit_test(test_geometry_pack SOURCES ${CMAKE_SOURCE_DIR}/tests/geometry/test_pack.c
               LIBS uhpc_geometry)
