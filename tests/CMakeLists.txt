add_executable(test_dem
  test_main.cpp
  test_contact_laws.cpp
  test_pairs.cpp
  test_geometry.cpp
  test_process.cpp
  test_structure.cpp
  test_compaction.cpp
  test_campaign.cpp
  test_fuzz_regressions.cpp
)
# HDF5 directly: the legacy run-file test rewrites datasets in place
target_link_libraries(test_dem PRIVATE nanopress_dem Catch2::Catch2 PkgConfig::HDF5MPI)
target_compile_definitions(test_dem PRIVATE NANOPRESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
include(Catch)
# OpenMP threads spin while they wait (GOMP's default); two such test processes side by side
# under ctest -j2 on 2 cores slowed each other down 30-fold. Passive waiting costs nothing here.
catch_discover_tests(test_dem EXTRA_ARGS -w NoTests PROPERTIES ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")

# Command-line behaviour: bad input is refused with a message naming the problem.
set(NP $<TARGET_FILE:nanopress>)
set(FAIL ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.sh)
add_test(NAME cli.bad_process COMMAND ${FAIL} "largest compression" ${NP} dem run --process 2:1)
add_test(NAME cli.bad_process_syntax COMMAND ${FAIL} "missing ':'" ${NP} dem run --process 11)
add_test(NAME cli.negative_pmax COMMAND ${FAIL} "pmax = -1 is out of range" ${NP} dem run --pmax -1)
add_test(NAME cli.too_few_particles COMMAND ${FAIL} "particles = 1 is out of range" ${NP} dem run --particles 1)
add_test(NAME cli.missing_input COMMAND ${FAIL} "cannot be read" ${NP} dem run --input /nonexistent/x.toml)
add_test(NAME cli.not_a_number COMMAND ${FAIL} "particles" ${NP} dem run --particles abc)
add_test(NAME cli.unknown_key COMMAND ${FAIL} "unknown key 'partcles'" ${NP} dem run --input ${CMAKE_CURRENT_SOURCE_DIR}/cli/misspelt.toml)
# found by fuzz/fuzz_input_file: an array for a one-value key was spliced in as command-line words
add_test(NAME cli.input_array_for_scalar COMMAND ${FAIL} "key 'output' takes one value, the file gives 2" ${NP} dem run --input ${PROJECT_SOURCE_DIR}/fuzz/regressions/fuzz_input_file/array_for_scalar.toml)
add_test(NAME cli.output_folder_missing COMMAND ${FAIL} "--output '/nonexistent/run.h5': folder '/nonexistent' does not exist" ${NP} dem run --particles 100 --output /nonexistent/run.h5)
add_test(NAME cli.negative_particles COMMAND ${FAIL} "--particles: '-5' must be an integer >= 0" ${NP} dem run --particles -5)
add_test(NAME cli.campaign_bad_run_value COMMAND ${FAIL} "bad_run_value.prm: subsection dem run: Could not convert: --particles = abc" ${NP} dem campaign ${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_run_value.prm --dry-run)
add_test(NAME cli.campaign_duplicate_process COMMAND ${FAIL} "'0:0' is listed twice" ${NP} dem campaign ${CMAKE_CURRENT_SOURCE_DIR}/cli/duplicate_process.prm --dry-run)
add_test(NAME cli.point_zero_max_steps COMMAND ${FAIL} "max-steps must be >= 1" ${NP} point --model ${PROJECT_SOURCE_DIR}/data/models/paper.json --max-steps 0)
add_test(NAME cli.point_model_overflow COMMAND ${FAIL} "crash-900965d5ebe78e3d502c9dbfcbf0ea831234ef9f: not valid JSON" ${NP} point --model ${PROJECT_SOURCE_DIR}/fuzz/regressions/fuzz_model_file/crash-900965d5ebe78e3d502c9dbfcbf0ea831234ef9f)
add_test(NAME cli.bad_law COMMAND ${FAIL} "allowed paper, hertz-mindlin" ${NP} dem run --law lj)
add_test(NAME cli.resume_wrong_settings COMMAND ${FAIL} "other settings" ${CMAKE_CURRENT_SOURCE_DIR}/cli/resume_mismatch.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/resume_mismatch)
add_test(NAME cli.tiny_run COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/tiny_run.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/tiny_run)
add_test(NAME cli.kill_and_resume COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/kill_resume.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/kill_resume)
add_test(NAME cli.non_finite_keeps_state COMMAND ${FAIL} "non-finite forces.*state written to" ${NP} dem run --particles 100 --max-steps 2 --hamaker-epsilon 1e308 --output ${CMAKE_CURRENT_BINARY_DIR}/non_finite.h5)
add_test(NAME cli.campaign_mpi_resume COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/campaign.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/campaign)
add_test(NAME cli.campaign_unknown_run_key COMMAND ${FAIL} "bad_run_key.prm:3: unknown key 'partcles' in 'subsection dem run'" ${NP} dem campaign ${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_run_key.prm)
add_test(NAME cli.campaign_owned_key COMMAND ${FAIL} "'seed' is set by the campaign" ${NP} dem campaign ${CMAKE_CURRENT_SOURCE_DIR}/cli/owned_key.prm)

# fem: the deal.II pressing solver (tests/fem); deal.II's flags on this target only.
find_package(deal.II 9.4 REQUIRED HINTS ${DEAL_II_DIR} /usr/share/cmake/deal.II)
add_executable(test_fem fem/test_fem_main.cpp fem/test_fem.cpp)
DEAL_II_SETUP_TARGET(test_fem)
target_link_libraries(test_fem nanopress_fem Catch2::Catch2)   # plain signature, as deal.II's macro uses
target_compile_definitions(test_fem PRIVATE NANOPRESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
catch_discover_tests(test_fem EXTRA_ARGS -w NoTests WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} PROPERTIES LABELS fem)
set(PRESS_TESTS ${CMAKE_CURRENT_SOURCE_DIR}/cli)
add_test(NAME fem.print_parameters COMMAND sh -c "$<TARGET_FILE:nanopress> press --print-parameters | grep -q 'set Coefficient'")
add_test(NAME fem.missing_scene COMMAND ${FAIL} "cannot" ${NP} press /nonexistent/scene.prm)
add_test(NAME fem.mpi_two_ranks COMMAND ${PRESS_TESTS}/press_mpi.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/press_mpi
  ${PROJECT_SOURCE_DIR}/examples/die_single_action.prm --set "Loading/Target pressure=1" --set "Mesh/Refinement=1" --set "Loading/Strain increment=0.02"
  --set "Friction/Coefficient=0.3" --set "Loading/Eject=false" --set "Material/Model file=${PROJECT_SOURCE_DIR}/data/models/paper.json")
add_test(NAME fem.outputs_and_plots COMMAND ${PRESS_TESTS}/press_outputs.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/press_outputs
  ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/examples/die_double_action.prm --set "Loading/Target pressure=1" --set "Mesh/Refinement=1" --set "Loading/Strain increment=0.02"
  --set "Material/Model file=${PROJECT_SOURCE_DIR}/data/models/paper.json")
add_test(NAME fem.amg_3d_two_ranks COMMAND env PRESS_MPI_TOL=1e-3 PRESS_MPI_COMPARE=phases ${PRESS_TESTS}/press_mpi.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/press_amg
  ${PROJECT_SOURCE_DIR}/examples/isostatic_hollow_3d.prm --set "Solver/Linear solver=gmres-amg" --set "Loading/Target pressure=0.05"
  --set "Material/Model file=${PROJECT_SOURCE_DIR}/data/models/paper.json" --set "Geometry/Mesh file=${PROJECT_SOURCE_DIR}/meshes/hollow_3d.msh")

# The continuum material (constitutive/): unit tests, tangent check, CI-size stress tests.
add_executable(test_constitutive
  test_main.cpp
  constitutive/test_model_file.cpp
  constitutive/test_elastic.cpp
  constitutive/test_return.cpp
  constitutive/test_stress.cpp
  constitutive/test_calibration_formulas.cpp
  constitutive/test_calibration.cpp
  constitutive/test_fuzz_regressions.cpp
  constitutive/test_robustness.cpp
  constitutive/test_unloading.cpp
  constitutive/test_reverse.cpp
  constitutive/test_refine.cpp
  constitutive/test_apex.cpp
  constitutive/test_shear_hardening.cpp
  constitutive/test_shear_path.cpp
  constitutive/test_local_jacobian.cpp
  constitutive/test_curve_compare.cpp
  constitutive/test_return_start.cpp
)
target_link_libraries(test_constitutive PRIVATE nanopress_constitutive nlohmann_json::nlohmann_json Catch2::Catch2)
# the local problem's internal headers (test_local_jacobian.cpp)
target_include_directories(test_constitutive PRIVATE ${PROJECT_SOURCE_DIR}/constitutive/src)
target_compile_definitions(test_constitutive PRIVATE NANOPRESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
catch_discover_tests(test_constitutive EXTRA_ARGS -w NoTests)

# `nanopress point` and `bench material`
# `nanopress press` (homogeneous block) against `nanopress point`, CSV against CSV
add_test(NAME cli.press_vs_point COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/press_vs_point.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/press_vs_point ${PROJECT_SOURCE_DIR})
add_test(NAME cli.point_run COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/point_run.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/point_run ${PROJECT_SOURCE_DIR})
add_test(NAME cli.point_model_flow_direction COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/point_model_flow_direction.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/point_model_flow_direction ${PROJECT_SOURCE_DIR})
add_test(NAME cli.point_bad_model_key COMMAND ${FAIL} "bad_model.json: yeild is not a known key" ${NP} point --model ${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_model.json)
add_test(NAME cli.point_missing_model COMMAND ${FAIL} "model file '/nonexistent.json' cannot be read" ${NP} point --model /nonexistent.json)
add_test(NAME cli.point_bad_process COMMAND ${FAIL} "largest compression" ${NP} point --model ${PROJECT_SOURCE_DIR}/data/models/paper.json --process 2:1)
add_test(NAME cli.bench_material_small COMMAND ${NP} bench material --model ${PROJECT_SOURCE_DIR}/data/models/paper.json --updates 20000 --stress-tests --fuzz 5000 --tangent-samples 50)
set_tests_properties(cli.bench_material_small PROPERTIES PASS_REGULAR_EXPRESSION "fuzz_ok: yes")
# the cold updates of bench material's states (benchmarks/material_cold_updates.cpp): the paper's
# model with the secant rule takes 1.84 Newton iterations per update since session 34's start on
# the linearised new surface (2.06 with the scale that held p / p_a, 3.36 before session 26's
# start); 2.0 and above fails
add_test(NAME bench.material_cold_updates COMMAND material_cold_updates ${PROJECT_SOURCE_DIR}/data/models/paper.json secant 2560)
set_tests_properties(bench.material_cold_updates PROPERTIES PASS_REGULAR_EXPRESSION "mean_newton_iterations 1\\.[0-9]+\n")

# `nanopress calibrate` (issue 4) on the small committed campaign tests/data/calibration_small
set(CAL_DATA ${PROJECT_SOURCE_DIR}/tests/data/calibration_small)
add_test(NAME cli.calibrate_small COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/calibrate_run.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/calibrate_small ${PROJECT_SOURCE_DIR})
add_test(NAME cli.calibrate_no_runs COMMAND ${FAIL} "runs' does not exist" ${NP} calibrate --data ${PROJECT_SOURCE_DIR}/tests/data --bootstrap 0 --out ${CMAKE_CURRENT_BINARY_DIR}/no_runs.json)
add_test(NAME cli.calibrate_level_not_reached COMMAND ${FAIL} "level\\(s\\) 0.9 never reached by process 1:1" ${NP} calibrate --data ${CAL_DATA} --levels 0.6,0.9 --bootstrap 0 --out ${CMAKE_CURRENT_BINARY_DIR}/unreached.json)
add_test(NAME cli.calibrate_bad_levels COMMAND ${FAIL} "--levels: 1.5" ${NP} calibrate --data ${CAL_DATA} --levels 0.6,1.5)
add_test(NAME cli.calibrate_flow_direction COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/calibrate_flow_direction.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/calibrate_flow_direction ${PROJECT_SOURCE_DIR})
add_test(NAME cli.calibrate_hold_out COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/calibrate_hold_out.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/calibrate_hold_out ${PROJECT_SOURCE_DIR})
add_test(NAME cli.calibrate_hold_out_isotropic COMMAND ${FAIL} "--hold-out: 1:1 cannot be held out" ${NP} calibrate --data ${CAL_DATA} --hold-out 1:1 --bootstrap 0 --out ${CMAKE_CURRENT_BINARY_DIR}/held_iso.json)
add_test(NAME cli.calibrate_hold_out_unknown COMMAND ${FAIL} "--hold-out: 0.3:0.3 is not a process of .*calibration_small \\(it has 0.5:1, " ${NP} calibrate --data ${CAL_DATA} --hold-out 0.3:0.3 --bootstrap 0 --out ${CMAKE_CURRENT_BINARY_DIR}/held_unknown.json)
add_test(NAME cli.calibrate_bad_shear_fade COMMAND ${FAIL} "--shear-fade: needs two solid fractions" ${NP} calibrate --data ${CAL_DATA} --shear-fade 0.5 0.45)

# the pipeline end to end on the small data set, with the report rendered in headless chromium
add_test(NAME cli.pipeline COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/pipeline.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/pipeline ${PROJECT_SOURCE_DIR})
set_tests_properties(cli.pipeline PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)
add_test(NAME cli.pipeline_bad_flow_direction COMMAND ${FAIL} "pipeline_bad_flow_direction.prm.*'flow direction' = 'lagged' \\(allowed: implicit, secant\\)" ${NP} pipeline ${CMAKE_CURRENT_SOURCE_DIR}/cli/pipeline_bad_flow_direction.prm)
add_test(NAME cli.pipeline_missing_data COMMAND ${FAIL} "DEM data set '/nonexistent' has no averaged curves" ${NP} pipeline ${CMAKE_CURRENT_SOURCE_DIR}/cli/pipeline_missing_data.prm)
# docs/input_reference.md is generated from the binary's own help: fail when it is out of date
add_test(NAME docs.input_reference COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/make_input_reference.py $<TARGET_FILE:nanopress> --check ${PROJECT_SOURCE_DIR}/docs/input_reference.md)
# FE checkpoint and resume: a press job killed with SIGKILL and resumed equals an uninterrupted run (1 and 2 ranks)
add_test(NAME cli.press_kill_and_resume COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/press_kill_resume.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/press_kill_resume
  ${PROJECT_SOURCE_DIR}/examples/die_single_action.prm --set "Mesh/Refinement=0" --set "Loading/Strain increment=0.02" --set "Material/Model file=${PROJECT_SOURCE_DIR}/data/models/paper.json")
# ... with the implicit flow rule, whose points start their returns from the roots of their accepted
# iterates (none carried across an increment or a checkpoint: the resumed run must equal the other)
add_test(NAME cli.press_kill_and_resume_implicit COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/press_kill_resume.sh ${NP} ${CMAKE_CURRENT_BINARY_DIR}/press_kill_resume_implicit
  ${PROJECT_SOURCE_DIR}/examples/die_single_action.prm --set "Mesh/Refinement=0" --set "Loading/Strain increment=0.01" --set "Material/Flow direction=implicit" --set "Material/Model file=${PROJECT_SOURCE_DIR}/data/models/paper.json")

# every Catch2 test case reaches CTest under its full name (a ";" cut the name: never run; and
# -w NoTests above makes a name that matches no test case fail instead of pass)
add_test(NAME tests.names_run_in_ctest COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_test_names.sh ${CMAKE_CURRENT_SOURCE_DIR})
# scripts/point_vs_dem_table.py's Student's t share (its --floor ceiling) against the hand values
# that test_curve_compare.cpp checks for constitutive's student_t_within
add_test(NAME scripts.point_vs_dem_t_within COMMAND /usr/bin/python3 -c
  "import sys, math; sys.path.insert(0, '${PROJECT_SOURCE_DIR}/scripts'); from point_vs_dem_table import t_within as t; assert abs(t(2, 1) - 2 / math.pi * math.atan(2)) < 1e-12; assert abs(t(2, 2) - 2 / math.sqrt(6)) < 1e-12; assert abs(t(2, 3) - 0.8606738) < 1e-6; assert abs(t(2, 5) - 0.8980605) < 1e-6; assert abs(t(2, 1000) - 0.95422) < 2e-5")
