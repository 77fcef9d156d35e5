# Every dependency is a Debian 12 package; a missing one stops configuration with the
# package to install.
macro(qsfv_require name debian_pkg)
  if(NOT ${name}_FOUND)
    message(FATAL_ERROR "qsfv: ${name} not found. Install it with: apt-get install -y ${debian_pkg}")
  endif()
endmacro()

find_package(Eigen3 3.4 QUIET CONFIG)
qsfv_require(Eigen3 libeigen3-dev)

find_package(SUNDIALS 6.4 QUIET CONFIG COMPONENTS cvode arkode nvecserial sunmatrixdense sunlinsoldense)
qsfv_require(SUNDIALS libsundials-dev)

find_package(NLopt 2.7 QUIET CONFIG PATHS /usr/lib/x86_64-linux-gnu/cmake/nlopt_cxx NO_DEFAULT_PATH)
if(NOT NLopt_FOUND OR NOT TARGET NLopt::nlopt_cxx)
  find_package(NLopt 2.7 QUIET CONFIG)
endif()
if(NOT TARGET NLopt::nlopt_cxx)
  set(NLopt_FOUND FALSE)
endif()
qsfv_require(NLopt libnlopt-cxx-dev)

find_package(HDF5 1.10 QUIET COMPONENTS C CXX)
if(HDF5_FOUND AND NOT TARGET hdf5::hdf5_cpp)
  set(HDF5_FOUND FALSE)
endif()
qsfv_require(HDF5 libhdf5-dev)

find_package(nlohmann_json 3.10 QUIET CONFIG)
qsfv_require(nlohmann_json nlohmann-json3-dev)

find_package(CLI11 2.0 QUIET CONFIG)
qsfv_require(CLI11 libcli11-dev)

find_package(OpenMP QUIET)

if(QSFV_BUILD_TESTS)
  find_package(GTest QUIET CONFIG)
  qsfv_require(GTest libgtest-dev)
endif()
if(QSFV_BUILD_BENCHMARKS)
  find_package(benchmark QUIET CONFIG)
  qsfv_require(benchmark libbenchmark-dev)
endif()

find_program(QSFV_GNUPLOT gnuplot)
if(NOT QSFV_GNUPLOT)
  message(WARNING "qsfv: gnuplot not found; reports will have no figures (apt-get install -y gnuplot-nox)")
endif()
