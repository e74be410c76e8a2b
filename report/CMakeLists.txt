# uhpc report: statistics (GSL), figures (cairo), HTML/JSON/CSV reports.
if(NOT CAIRO_FOUND)
  message(FATAL_ERROR "uhpc report needs cairo (Debian package libcairo2-dev)")
endif()
add_library(uhpc_report STATIC csv.c stats.c plot.c html.c table_fit.c results.c correlation.c run.c runs.c)
target_link_libraries(uhpc_report PUBLIC uhpc_core PkgConfig::GSL PkgConfig::CAIRO
                                         PkgConfig::JANSSON OpenSSL::Crypto m)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_SOURCES ${CMAKE_SOURCE_DIR}/tools/cmd_report.c)
set_property(GLOBAL APPEND PROPERTY UHPC_TOOL_LIBS uhpc_report)
