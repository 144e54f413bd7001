cmake_minimum_required(VERSION 3.20)
project(dfm C)

set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_C_FLAGS_RELEASE "-O3 -march=haswell -mtune=haswell -DNDEBUG")
set(CMAKE_C_FLAGS_RELWITHDEBINFO "-O2 -g -march=haswell")

option(DFM_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)

# Every symbol is hidden unless marked DFM_API (include/dfm/common.h): libdfm exports exactly
# what its public headers declare. The internal libraries are position-independent so that
# libdfm.so can be linked from them; neither changes a computed number.
set(CMAKE_C_VISIBILITY_PRESET hidden)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

add_compile_options(-Wall -Wextra -Werror -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE)
if(DFM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- dependencies (Debian packages, see tools/install-deps.sh) ----
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)
pkg_check_modules(ARPACK REQUIRED IMPORTED_TARGET arpack)
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke)
pkg_check_modules(CYAML REQUIRED IMPORTED_TARGET libcyaml)
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
find_package(OpenMP REQUIRED)
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SSCONFIG_LIBRARY suitesparseconfig REQUIRED)
find_library(M_LIBRARY m REQUIRED)
# MPI (Open MPI: libopenmpi-dev) for data-parallel training and evaluation under mpirun
# (train/dist.h). Optional: without it dfm builds and runs as one process.
option(DFM_MPI "Use MPI when it is found (mpirun -np N dfm train / eval)" ON)
if(DFM_MPI)
  find_package(MPI COMPONENTS C QUIET)
endif()
if(MPI_C_FOUND)
  message(STATUS "dfm: MPI ${MPI_C_VERSION} found: mpirun -np N dfm train/eval splits the work")
else()
  message(STATUS "dfm: MPI not used (DFM_MPI=${DFM_MPI}, found: ${MPI_C_FOUND}): dfm runs as one process")
endif()

set(DFM_DATA_DEFAULT "${CMAKE_SOURCE_DIR}/../shared/data")

# ---- libraries ----
# core: errors, RNG, arena, timers, small file formats and PNG plots (no numerics).
file(GLOB CORE_SRC CONFIGURE_DEPENDS src/core/*.c)
add_library(dfm_core STATIC ${CORE_SRC})
target_include_directories(dfm_core PUBLIC src include)  # include/: DfmError (dfm/common.h)
target_link_libraries(dfm_core PUBLIC ${M_LIBRARY} OpenMP::OpenMP_C PkgConfig::PNG)  # png_plot.c

# geom: meshes and operators, double precision, nothing of learning.
file(GLOB GEOM_SRC CONFIGURE_DEPENDS src/geom/*.c)
add_library(dfm_geom STATIC ${GEOM_SRC})
target_include_directories(dfm_geom PUBLIC src ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(dfm_geom PUBLIC dfm_core ${CHOLMOD_LIBRARY} ${SSCONFIG_LIBRARY}
  PkgConfig::ARPACK PkgConfig::LAPACKE PkgConfig::OPENBLAS OpenMP::OpenMP_C)

# fmap: functional-map math in double (point maps, ZoomOut, evaluation). Its autograd ops
# (the FM layer, the losses: src/fmap/ops/) go into the learn libraries below.
file(GLOB FMAP_SRC CONFIGURE_DEPENDS src/fmap/*.c)
file(GLOB FMAP_OP_SRC CONFIGURE_DEPENDS src/fmap/ops/*.c)
add_library(dfm_fmap STATIC ${FMAP_SRC})
target_include_directories(dfm_fmap PUBLIC src)
target_link_libraries(dfm_fmap PUBLIC dfm_geom)

# learn: autograd, nn, the autograd ops of fmap and the registry of all those ops
# (src/learn), compiled once per real type (see src/autograd/real.h).
file(GLOB AUTOGRAD_SRC CONFIGURE_DEPENDS src/autograd/*.c)
file(GLOB NN_SRC CONFIGURE_DEPENDS src/nn/*.c)
file(GLOB LEARN_SRC CONFIGURE_DEPENDS src/learn/*.c)
foreach(variant f32 f64)
  add_library(dfm_learn_${variant} STATIC ${AUTOGRAD_SRC} ${NN_SRC} ${FMAP_OP_SRC} ${LEARN_SRC})
  target_include_directories(dfm_learn_${variant} PUBLIC src)
  target_link_libraries(dfm_learn_${variant} PUBLIC dfm_fmap dfm_geom dfm_core
    PkgConfig::OPENBLAS PkgConfig::LAPACKE OpenMP::OpenMP_C)
  if(variant STREQUAL "f64")
    target_compile_definitions(dfm_learn_${variant} PUBLIC DFM_REAL_DOUBLE)
  endif()
endforeach()

# viz: pictures of meshes and maps (software rasteriser, PNG through libpng).
file(GLOB VIZ_SRC CONFIGURE_DEPENDS src/viz/*.c)
add_library(dfm_viz STATIC ${VIZ_SRC})
target_include_directories(dfm_viz PUBLIC src)
target_link_libraries(dfm_viz PUBLIC dfm_geom dfm_core)

# train: everything of training and evaluation that is not the command line (configs, the
# loss terms and their log, datasets, the training pipeline, validation, checkpoints, progress
# output, the demo data), in float.
# The dfm program, the tests and the benchmarks link it.
file(GLOB TRAIN_LIB_SRC CONFIGURE_DEPENDS train/*.c)
list(REMOVE_ITEM TRAIN_LIB_SRC ${CMAKE_SOURCE_DIR}/train/main.c)
file(GLOB TRAIN_CMD_SRC CONFIGURE_DEPENDS train/cmd_*.c)
list(REMOVE_ITEM TRAIN_LIB_SRC ${TRAIN_CMD_SRC})
add_library(dfm_train STATIC ${TRAIN_LIB_SRC})
target_include_directories(dfm_train PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(dfm_train PUBLIC dfm_learn_f32 dfm_viz PkgConfig::CYAML PkgConfig::YAML)
if(MPI_C_FOUND)
  target_compile_definitions(dfm_train PRIVATE DFM_HAVE_MPI)
  target_link_libraries(dfm_train PUBLIC MPI::MPI_C)
endif()

# ---- the dfm program: main.c and one cmd_<name>.c per command ----
add_executable(dfm train/main.c ${TRAIN_CMD_SRC})
target_link_libraries(dfm PRIVATE dfm_train)

# ---- libdfm: the public C API (include/dfm/*.h, implemented in lib/) ----
# Shared (libdfm.so.0) and static (libdfm.a), both holding the internal libraries they need
# and exporting only the DFM_API functions (tests/lib/test_symbols.sh checks both).
file(GLOB LIBDFM_SRC CONFIGURE_DEPENDS lib/*.c)
add_library(dfm_api OBJECT ${LIBDFM_SRC})
target_include_directories(dfm_api PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(dfm_api PRIVATE dfm_train)
add_library(dfm_shared SHARED $<TARGET_OBJECTS:dfm_api>)
set_target_properties(dfm_shared PROPERTIES OUTPUT_NAME dfm EXPORT_NAME dfm VERSION 0.1.0 SOVERSION 0)
target_include_directories(dfm_shared INTERFACE $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(dfm_shared PRIVATE dfm_train)
# --exclude-libs: nothing of the internal archives is exported, whatever its visibility.
target_link_options(dfm_shared PRIVATE -Wl,--no-undefined -Wl,--exclude-libs,ALL)
# The static library: the API objects and the archive members they need, linked into one
# relocatable object whose hidden symbols are made local (tools/make_static_lib.sh).
set(LIBDFM_INTERNAL dfm_train dfm_learn_f32 dfm_viz dfm_fmap dfm_geom dfm_core)
set(LIBDFM_STATIC ${CMAKE_BINARY_DIR}/libdfm.a)
set(LIBDFM_ARCHIVES)
foreach(t ${LIBDFM_INTERNAL})
  list(APPEND LIBDFM_ARCHIVES $<TARGET_FILE:${t}>)
endforeach()
add_custom_command(OUTPUT ${LIBDFM_STATIC}
  COMMAND bash ${CMAKE_SOURCE_DIR}/tools/make_static_lib.sh ${LIBDFM_STATIC} "$<TARGET_OBJECTS:dfm_api>"
          ${LIBDFM_ARCHIVES}
  DEPENDS dfm_api ${LIBDFM_INTERNAL} $<TARGET_OBJECTS:dfm_api> ${CMAKE_SOURCE_DIR}/tools/make_static_lib.sh
  COMMAND_EXPAND_LISTS VERBATIM COMMENT "libdfm.a")
add_custom_target(dfm_static ALL DEPENDS ${LIBDFM_STATIC})

# ---- install: the program, libdfm (headers, libraries, dfm.pc, CMake package), the models ----
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS dfm RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS dfm_shared EXPORT dfmTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES ${LIBDFM_STATIC} DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/dfm DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT dfmTargets NAMESPACE dfm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dfm)
configure_package_config_file(tools/dfmConfig.cmake.in ${CMAKE_BINARY_DIR}/dfmConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dfm)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/dfmConfigVersion.cmake VERSION 0.1.0
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/dfmConfig.cmake ${CMAKE_BINARY_DIR}/dfmConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dfm)
file(RELATIVE_PATH DFM_PC_TO_PREFIX /p/${CMAKE_INSTALL_LIBDIR}/pkgconfig /p)  # "../.." for lib
configure_file(tools/dfm.pc.in ${CMAKE_BINARY_DIR}/dfm.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/dfm.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
install(DIRECTORY checkpoints/ DESTINATION ${CMAKE_INSTALL_DATADIR}/dfm/checkpoints)

# ---- tests: tests/<area>/test_*.c, one executable each; *_f64.c link the double build.
# Shell tests tests/<area>/test_*.sh run with DFM_BIN set to the dfm program.
# Exit code 77 means skipped (e.g. no data outside CI).
enable_testing()
file(GLOB_RECURSE TEST_C CONFIGURE_DEPENDS tests/*/test_*.c)
foreach(src ${TEST_C})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE tests ${CMAKE_SOURCE_DIR})
  if(name MATCHES "_f64$")
    target_link_libraries(${name} PRIVATE dfm_learn_f64 dfm_viz PkgConfig::CMOCKA)
  elseif(name STREQUAL "test_api")  # libdfm's public API, linked as a user links it
    target_link_libraries(${name} PRIVATE dfm_shared PkgConfig::CMOCKA ${M_LIBRARY})
  else()
    target_link_libraries(${name} PRIVATE dfm_train PkgConfig::CMOCKA)
  endif()
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77
    ENVIRONMENT "DFM_SOURCE_DIR=${CMAKE_SOURCE_DIR};DFM_DATA_DEFAULT=${DFM_DATA_DEFAULT}")
endforeach()
file(GLOB_RECURSE TEST_SH CONFIGURE_DEPENDS tests/*/test_*.sh)
foreach(src ${TEST_SH})
  get_filename_component(name ${src} NAME_WE)
  add_test(NAME ${name} COMMAND bash ${src})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77
    ENVIRONMENT "DFM_BIN=$<TARGET_FILE:dfm>;DFM_SOURCE_DIR=${CMAKE_SOURCE_DIR};DFM_DATA_DEFAULT=${DFM_DATA_DEFAULT};DFM_BUILD_DIR=${CMAKE_BINARY_DIR};DFM_LIBRARY=$<TARGET_FILE:dfm_shared>;DFM_STATIC_LIBRARY=${LIBDFM_STATIC};DFM_SANITIZE=$<BOOL:${DFM_SANITIZE}>")
endforeach()

# ---- benchmarks: bench/<name>.c -> bench_<name> (run through bench/run NAME) ----
file(GLOB BENCH_C CONFIGURE_DEPENDS bench/*.c)
foreach(src ${BENCH_C})
  get_filename_component(name ${src} NAME_WE)
  add_executable(bench_${name} ${src})
  target_include_directories(bench_${name} PRIVATE ${CMAKE_SOURCE_DIR})
  target_link_libraries(bench_${name} PRIVATE dfm_train)
endforeach()
