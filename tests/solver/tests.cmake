# solver tests: analytic law checks first, then small simulations
set(_s ${CMAKE_SOURCE_DIR}/tests/solver)
uhpc_unit_test(test_bond_laws SOURCES ${_s}/test_bond_laws.c LIBS uhpc_solver)
uhpc_unit_test(test_fatigue_run SOURCES ${_s}/test_fatigue_run.c LIBS uhpc_solver)
