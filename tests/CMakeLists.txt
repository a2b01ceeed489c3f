find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary per ctest label; every tests/<label>/*.cpp belongs to it.
function(cardiobo_test_binary label)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${label}/*.cpp)
  if(NOT sources)
    return()
  endif()
  set(target cardiobo_${label}_tests)
  add_executable(${target} ${sources} ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp)
  target_include_directories(${target} PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(${target} PRIVATE cardiobo_lib GTest::gtest_main HDF5::HDF5 ${CARDIOBO_YAML_TARGET} OpenMP::OpenMP_CXX)
  target_compile_definitions(${target} PRIVATE
    CARDIOBO_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    CARDIOBO_EXECUTABLE="$<TARGET_FILE:cardiobo>")
  add_dependencies(${target} cardiobo)
  # ctest runs tests side by side on every core; OpenMP threads that spin at each time step's
  # barrier would then fight over the cores and run many times slower. One thread per test.
  # A test that runs cardiobo starts it as an MPI singleton; without the daemon a singleton would
  # start (ess_singleton_isolated), each run starts 0.15 s sooner, over hundreds of runs.
  gtest_discover_tests(${target} PROPERTIES LABELS ${label} ENVIRONMENT "OMP_NUM_THREADS=1;OMPI_MCA_ess_singleton_isolated=1"
                       DISCOVERY_MODE PRE_TEST ${ARGN})
endfunction()

cardiobo_test_binary(unit)
cardiobo_test_binary(regression)
cardiobo_test_binary(cuda)

# A test binary copied away from its build finds the repository files through CARDIOBO_SOURCE_DIR.
add_test(NAME support.test_binaries_travel
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/support/test_binaries_travel.sh $<TARGET_FILE:cardiobo_unit_tests>
                 ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(support.test_binaries_travel PROPERTIES LABELS unit)

# Backend tests are written once and instantiated per backend (tests/backend): the CPU instances
# run with the unit tests, the CUDA ones carry the cuda label and skip without a device.
add_executable(cardiobo_backend_tests ${CMAKE_CURRENT_SOURCE_DIR}/backend/test_ensemble_backends.cpp
                                      ${CMAKE_CURRENT_SOURCE_DIR}/backend/test_vae_backends.cpp
                                      ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp)
target_include_directories(cardiobo_backend_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(cardiobo_backend_tests PRIVATE cardiobo_lib GTest::gtest_main HDF5::HDF5 OpenMP::OpenMP_CXX)
target_compile_definitions(cardiobo_backend_tests PRIVATE
  CARDIOBO_SOURCE_DIR="${CMAKE_SOURCE_DIR}" CARDIOBO_EXECUTABLE="$<TARGET_FILE:cardiobo>")
gtest_discover_tests(cardiobo_backend_tests TEST_FILTER "*/cpu_*" PROPERTIES LABELS unit
                     ENVIRONMENT OMP_NUM_THREADS=1 DISCOVERY_MODE PRE_TEST)
gtest_discover_tests(cardiobo_backend_tests TEST_FILTER "*/cuda_*" PROPERTIES LABELS cuda
                     ENVIRONMENT OMP_NUM_THREADS=1 DISCOVERY_MODE PRE_TEST)

# The layering rule on the sources (docs/architecture.md, "The rooms"): core free of io,
# of the CUDA build flag and of the backends' private headers; each room of the core using only the rooms it may.
foreach(check io cuda backends rooms)
  add_test(NAME layering.${check} COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/unit/check_layering.sh ${CMAKE_SOURCE_DIR} ${check})
  set_tests_properties(layering.${check} PROPERTIES LABELS unit)
endforeach()

# MPI tests run as whole programs under mpirun -n 2 (label mpi), when MPI is built.
if(CARDIOBO_HAVE_MPI)
  add_executable(cardiobo_mpi_tests ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_comm.cpp)
  target_link_libraries(cardiobo_mpi_tests PRIVATE cardiobo_lib GTest::gtest)
  set(CARDIOBO_MPIRUN ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe)
  # OpenMPI refuses root unless told; CI and containers run as root.
  set(CARDIOBO_MPI_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
  string(REPLACE ";" " " CARDIOBO_MPIRUN_TEXT "${CARDIOBO_MPIRUN}")
  add_test(NAME mpi.communicator COMMAND ${CARDIOBO_MPIRUN} $<TARGET_FILE:cardiobo_mpi_tests>)
  add_test(NAME mpi.geometry_under_mpirun
           COMMAND sh -c "${CARDIOBO_MPIRUN_TEXT} \"$1\" geometry -q --nodes 400 -o \"$2/mpi.h5\" && \"$1\" info \"$2/mpi.h5\""
                   sh $<TARGET_FILE:cardiobo> ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(mpi.geometry_under_mpirun PROPERTIES
    PASS_REGULAR_EXPRESSION "cardiobo.heart v1")
  set_tests_properties(mpi.communicator mpi.geometry_under_mpirun PROPERTIES
    LABELS mpi ENVIRONMENT "${CARDIOBO_MPI_ENV}" PROCESSORS 2)
  # `mpirun -n 2 cardiobo estimate` against a serial run; a plain program that launches mpirun itself.
  add_executable(cardiobo_mpi_cli_tests ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_cli_estimate_mpi.cpp
                                        ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp)
  target_include_directories(cardiobo_mpi_cli_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(cardiobo_mpi_cli_tests PRIVATE cardiobo_lib GTest::gtest_main HDF5::HDF5)
  target_compile_definitions(cardiobo_mpi_cli_tests PRIVATE
    CARDIOBO_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    CARDIOBO_EXECUTABLE="$<TARGET_FILE:cardiobo>"
    CARDIOBO_MPIRUN="${CARDIOBO_MPIRUN_TEXT}"
    CARDIOBO_MPIEXEC_RANKS="${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG}")
  add_dependencies(cardiobo_mpi_cli_tests cardiobo)
  add_test(NAME mpi.estimate_serial_trace COMMAND cardiobo_mpi_cli_tests)
  set_tests_properties(mpi.estimate_serial_trace PROPERTIES
    LABELS mpi ENVIRONMENT "${CARDIOBO_MPI_ENV};OMP_NUM_THREADS=1" PROCESSORS 2)
  # cardiobo as srun starts a task without PMIx (the variables set by hand): one line naming
  # --mpi=pmix, not Open MPI's abort; skipped (77) where this MPI needs no PMIx under srun.
  add_test(NAME mpi.srun_without_pmix
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_srun_without_pmix.sh $<TARGET_FILE:cardiobo>)
  set_tests_properties(mpi.srun_without_pmix PROPERTIES LABELS "unit;mpi" SKIP_RETURN_CODE 77)
endif()

# The plotting tools, on synthetic files the test writes itself (Debian's python3 with h5py).
if(EXISTS /usr/bin/python3)
  add_test(NAME python.plot_tools COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/test_plot_tools.py)
  set_tests_properties(python.plot_tools PROPERTIES LABELS unit)
  # tools/plot_latent.py's NumPy VAE against `cardiobo encode`/`decode` on tiny trained VAEs (~30 s).
  add_test(NAME python.plot_latent
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/test_plot_latent.py $<TARGET_FILE:cardiobo>)
  set_tests_properties(python.plot_latent PROPERTIES LABELS regression ENVIRONMENT OMP_NUM_THREADS=1)
  # tools/plot_bo.py on synthetic estimate and VAE files (a few seconds).
  add_test(NAME python.plot_bo COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/test_plot_bo.py)
  set_tests_properties(python.plot_bo PROPERTIES LABELS unit)
  # tools/plot_study.py on a synthetic `cardiobo experiment` folder (a few seconds).
  add_test(NAME python.plot_study COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/test_plot_study.py)
  set_tests_properties(python.plot_study PROPERTIES LABELS unit)
  # tools/kill_resume.py, one trial of each long job (train, estimate, experiment): SIGKILLed at a
  # random moment and resumed, bit-identical to an uninterrupted run (~25 s; 20 trials by hand,
  # docs/reliability.md).
  add_test(NAME reliability.kill_and_resume
           COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/kill_resume.py --cardiobo $<TARGET_FILE:cardiobo> --trials 1)
  set_tests_properties(reliability.kill_and_resume PROPERTIES LABELS regression ENVIRONMENT OMP_NUM_THREADS=1)
endif()

# jobs/*.slurm without SLURM, end to end on a 400-node heart (~25 s): every stage's output checked
# with `cardiobo info`; estimate and experiment under mpirun -n 2 when MPI is built.
add_test(NAME jobs.run_without_slurm
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/jobs/test_jobs.sh $<TARGET_FILE:cardiobo> ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(jobs.run_without_slurm PROPERTIES LABELS regression PROCESSORS 2 ENVIRONMENT
  "OMP_NUM_THREADS=1;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")

# jobs/*.slurm on a private single-node Slurm as Debian 12 ships it (MpiDefault=none, no GPUs):
# the chain submitted with jobs/submit.sh and sbatch dependencies on a CPU-only partition, estimate
# and experiment on 2 ranks through srun, a requeued estimate resumed (~90 s). Skipped (77) without
# the packages (CARDIOBO_SLURM=1 tools/setup.sh) or root. Serial: it fills both cores of the node.
add_test(NAME jobs.run_on_slurm
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/jobs/test_slurm.sh $<TARGET_FILE:cardiobo> ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(jobs.run_on_slurm PROPERTIES LABELS slurm SKIP_RETURN_CODE 77 RUN_SERIAL ON TIMEOUT 600)

# tools/round.sh (the paper's studies in rounds) at CI size on the CPU: steps put off, a study run
# to the end and packed, restored on another copy of the tree and skipped (~15 s).
add_test(NAME jobs.round_resumes_on_another_machine
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/jobs/test_round.sh $<TARGET_FILE:cardiobo> ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(jobs.round_resumes_on_another_machine PROPERTIES LABELS regression PROCESSORS 2
                     ENVIRONMENT "OMP_NUM_THREADS=1;OMPI_MCA_ess_singleton_isolated=1")

# `cmake --install` and a program of one's own on the installed library (examples/heart_summary).
add_test(NAME install.find_package_example
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/test_install.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(install.find_package_example PROPERTIES LABELS regression PROCESSORS 2
                     ENVIRONMENT "OMP_NUM_THREADS=1;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")

# ---- fuzz replay: each fuzz target (tests/fuzz) run over its saved inputs, tests/data/fuzz/<target>/
# (label unit, fuzz_replay.<target>); a CARDIOBO_FUZZ build makes the libFuzzer binaries instead.
if(NOT CARDIOBO_FUZZ)
  add_subdirectory(fuzz)
endif()

# The row blocks' test sums its reference without contraction, as the CPU simulator does.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/unit/test_row_blocks.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
