# The C API from CMake: cargo builds the static library (monitor-c/, its own workspace), CMake
# imports it as tp2p::monitor and links it into `example` (main.c, the README's C example).
# `cmake --install` also installs the library, the headers and a pkg-config file
# (tp2p-monitor.pc), for builds that use pkg-config instead:
#
#   cmake -S examples/c -B build && cmake --build build && (cd ../.. && build/example)
#   cmake --install build --prefix /opt/tp2p
#   cc main.c $(PKG_CONFIG_PATH=/opt/tp2p/lib/pkgconfig pkg-config --cflags --libs tp2p-monitor)
cmake_minimum_required(VERSION 3.16)
project(tp2p_c_example VERSION 0.1.0 LANGUAGES C)

set(TP2P_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." CACHE PATH "The tp2p repository")
set(TP2P_CARGO "cargo" CACHE STRING "The cargo that builds tp2p-monitor-c")
set(TP2P_CARGO_TARGET_DIR "${CMAKE_CURRENT_BINARY_DIR}/cargo" CACHE PATH "cargo's target directory")
set(TP2P_C_DIR "${TP2P_ROOT}/monitor-c")
set(TP2P_LIB "${TP2P_CARGO_TARGET_DIR}/release/libtp2p_monitor_c.a")

# Always ask cargo (it rebuilds only what changed); the library is its by-product.
add_custom_target(tp2p_monitor_c_cargo
    COMMAND "${TP2P_CARGO}" rustc --release --locked --crate-type staticlib
            --manifest-path "${TP2P_C_DIR}/Cargo.toml"
            --target-dir "${TP2P_CARGO_TARGET_DIR}"
    BYPRODUCTS "${TP2P_LIB}"
    WORKING_DIRECTORY "${TP2P_C_DIR}"
    COMMENT "cargo rustc --release --crate-type staticlib (tp2p-monitor-c)"
    USES_TERMINAL)

add_library(tp2p::monitor STATIC IMPORTED GLOBAL)
set_target_properties(tp2p::monitor PROPERTIES
    IMPORTED_LOCATION "${TP2P_LIB}"
    INTERFACE_INCLUDE_DIRECTORIES "${TP2P_C_DIR}/include")
add_dependencies(tp2p::monitor tp2p_monitor_c_cargo)

add_executable(example main.c)
set_target_properties(example PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(example PRIVATE -Wall -Wextra -Werror -pedantic)
target_link_libraries(example PRIVATE tp2p::monitor)

# Install: lib/libtp2p_monitor_c.a, include/tp2p_monitor.h(pp), lib/pkgconfig/tp2p-monitor.pc.
include(GNUInstallDirs)
install(FILES "${TP2P_LIB}" DESTINATION "${CMAKE_INSTALL_LIBDIR}")
install(FILES "${TP2P_C_DIR}/include/tp2p_monitor.h" "${TP2P_C_DIR}/include/tp2p_monitor.hpp"
    DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
# Written at install time, so that `cmake --install --prefix P` puts P in it.
install(CODE "
    set(PROJECT_VERSION \"${PROJECT_VERSION}\")
    set(CMAKE_INSTALL_LIBDIR \"${CMAKE_INSTALL_LIBDIR}\")
    set(CMAKE_INSTALL_INCLUDEDIR \"${CMAKE_INSTALL_INCLUDEDIR}\")
    configure_file(\"${TP2P_C_DIR}/tp2p-monitor.pc.in\" \"${CMAKE_CURRENT_BINARY_DIR}/tp2p-monitor.pc\" @ONLY)
")
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/tp2p-monitor.pc"
    DESTINATION "${CMAKE_INSTALL_LIBDIR}/pkgconfig")
