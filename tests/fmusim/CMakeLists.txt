# fmusim, the Modelica Association's reference importer (Reference-FMUs, fmusim/), built against
# the system's libraries (Debian: libsundials-dev, libminizip-dev, libxml2-dev, zlib1g-dev)
# instead of the static ones its own build script downloads. REFERENCE_FMUS_DIR is the root of a
# Reference-FMUs source tree (v0.0.39: tests/fmusim/SHA256SUMS; the files used are kept in
# tests/fmusim/reference-fmus); tests/fmusim/build.sh runs this.
cmake_minimum_required(VERSION 3.18)
project(fmusim C)

set(REFERENCE_FMUS_DIR "" CACHE PATH "root of the Reference-FMUs sources")
if (NOT EXISTS "${REFERENCE_FMUS_DIR}/fmusim/fmusim.c")
  message(FATAL_ERROR "REFERENCE_FMUS_DIR = '${REFERENCE_FMUS_DIR}' has no fmusim/fmusim.c")
endif ()
set(R "${REFERENCE_FMUS_DIR}")

find_package(LibXml2 REQUIRED)
find_package(ZLIB REQUIRED)
find_path(MINIZIP_INCLUDE_DIR unzip.h PATH_SUFFIXES minizip REQUIRED)
find_library(MINIZIP_LIBRARY minizip REQUIRED)
find_path(CVODE_INCLUDE_DIR cvode/cvode.h REQUIRED)
foreach (lib sundials_cvode sundials_nvecserial sundials_sunmatrixdense sundials_sunlinsoldense)
  find_library(${lib}_LIBRARY ${lib} REQUIRED)
  list(APPEND SUNDIALS_LIBRARIES ${${lib}_LIBRARY})
endforeach ()

file(GLOB FMUSIM_SOURCES "${R}/fmusim/*.c")
add_executable(fmusim
  ${FMUSIM_SOURCES}
  "${R}/src/FMI.c" "${R}/src/FMI1.c" "${R}/src/FMI2.c" "${R}/src/FMI3.c"
  "${R}/src/structured_variable_name.yy.c" "${R}/src/structured_variable_name.tab.c")
target_include_directories(fmusim PRIVATE "${R}/fmusim" "${R}/include" ${CVODE_INCLUDE_DIR} ${MINIZIP_INCLUDE_DIR})
# SUNDIALS 6 (Debian 12) takes a plain pointer where SUNDIALS 7 has SUN_COMM_NULL.
# Its own code, not this project's: no warnings.
target_compile_options(fmusim PRIVATE -w)
target_compile_definitions(fmusim PRIVATE FMUSIM_VERSION="v0.0.39" SUN_COMM_NULL=NULL)
target_link_libraries(fmusim PRIVATE LibXml2::LibXml2 ZLIB::ZLIB ${MINIZIP_LIBRARY} ${SUNDIALS_LIBRARIES} ${CMAKE_DL_LIBS} m)
