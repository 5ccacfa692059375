# Tests of the rod adapter, each linked to the lowest stage target it needs (so that a build
# with WARMSTART_SKIP_DIRS keeps the tests of what it builds): kernels and model, projection
# system, direct solver, the step against theory, scenes, learning, data, and the adapter and
# solver conformance suites.
warmstart_add_test(NAME rod_kernels_test SOURCES rod_kernels_test.cc LIBRARIES rod_model)
warmstart_add_test(NAME rod_model_test SOURCES rod_model_test.cc LIBRARIES rod_model)
warmstart_add_test(NAME projection_system_test SOURCES projection_system_test.cc
                   LIBRARIES rod_solve)
warmstart_add_test(NAME block_tridiagonal_solver_test SOURCES block_tridiagonal_solver_test.cc
                   LIBRARIES rod_solve)
warmstart_add_test(NAME block_tridiagonal_conformance_test
                   SOURCES block_tridiagonal_conformance_test.cc
                   LIBRARIES rod_solve warmstart_testing)
if(TARGET block_tridiagonal_conformance_test)
  target_include_directories(block_tridiagonal_conformance_test
                             PRIVATE ${PROJECT_SOURCE_DIR}/tests/conformance)
endif()
warmstart_add_test(NAME tree_ldlt_conformance_test SOURCES tree_ldlt_conformance_test.cc
                   LIBRARIES rod_solve warmstart_testing)
if(TARGET tree_ldlt_conformance_test)
  target_include_directories(tree_ldlt_conformance_test
                             PRIVATE ${PROJECT_SOURCE_DIR}/tests/conformance)
endif()
warmstart_add_test(NAME rod_simulator_test SOURCES rod_simulator_test.cc LIBRARIES rod_solve)
warmstart_add_test(NAME assembly_test SOURCES assembly_test.cc LIBRARIES rod_solve)
warmstart_add_test(NAME contact_geometry_test SOURCES contact_geometry_test.cc
                   LIBRARIES rod_contacts)
warmstart_add_test(NAME spatial_hash_test SOURCES spatial_hash_test.cc LIBRARIES rod_contacts)
warmstart_add_test(NAME rod_contacts_test SOURCES rod_contacts_test.cc LIBRARIES rod_contacts)
warmstart_add_test(NAME rod_learned_warm_start_test SOURCES rod_learned_warm_start_test.cc
                   LIBRARIES rod_learning)
warmstart_add_test(NAME rod_adapter_conformance_test SOURCES rod_adapter_conformance_test.cc
                   LIBRARIES rod_learning)
if(TARGET rod_adapter_conformance_test)
  target_include_directories(rod_adapter_conformance_test
                             PRIVATE ${PROJECT_SOURCE_DIR}/tests/conformance)
endif()
warmstart_add_test(NAME rod_dataset_test SOURCES rod_dataset_test.cc LIBRARIES rod_data)
# With rodsim's assembly samplers (apps/rodsim/assembly_samples.cc: tree and net ranges).
warmstart_add_test(NAME rod_assembly_learning_test
                   SOURCES rod_assembly_learning_test.cc
                           ${PROJECT_SOURCE_DIR}/apps/rodsim/assembly_samples.cc
                   LIBRARIES rod rod_data)
if(TARGET rod_assembly_learning_test)
  target_include_directories(rod_assembly_learning_test PRIVATE ${PROJECT_SOURCE_DIR}/apps/rodsim)
endif()
warmstart_add_test(NAME rod_ceres_step_test SOURCES rod_ceres_step_test.cc
                   LIBRARIES rod_ceres rod_solve)
warmstart_add_test(NAME scene_test SOURCES scene_test.cc LIBRARIES rod)
warmstart_add_test(NAME assembly_block_cholesky_test SOURCES assembly_block_cholesky_test.cc
                   LIBRARIES rod)
warmstart_add_test(NAME assembly_hard_cases_test SOURCES assembly_hard_cases_test.cc LIBRARIES rod)

# rodsim generate and evaluate sharded over two ranks give the serial outputs (when rodsim is
# built with MPI).
if(TARGET rodsim)
  find_package(MPI QUIET COMPONENTS C)
  if(MPI_C_FOUND AND MPIEXEC_EXECUTABLE)
    add_test(NAME RodsimGenerateOverTwoRanksWritesTheSerialBytes
             COMMAND ${CMAKE_COMMAND} -DRODSIM=$<TARGET_FILE:rodsim> -DMPIEXEC=${MPIEXEC_EXECUTABLE}
                     -DOUTPUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/mpi_generate
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/rodsim_mpi_generate_test.cmake)
    add_test(NAME RodsimEvaluateOverTwoRanksPrintsTheSerialTable
             COMMAND ${CMAKE_COMMAND} -DRODSIM=$<TARGET_FILE:rodsim> -DMPIEXEC=${MPIEXEC_EXECUTABLE}
                     -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/rodsim_mpi_evaluate_test.cmake)
    # OpenMPI runs as root (CI) and with more ranks than detected slots only when told to, and in
    # containers without ptrace only without its single-copy transport (cmake/WarmstartPetsc.cmake).
    set_tests_properties(RodsimGenerateOverTwoRanksWritesTheSerialBytes
                         RodsimEvaluateOverTwoRanksPrintsTheSerialTable PROPERTIES
      ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1;OMPI_MCA_btl_vader_single_copy_mechanism=none"
      PROCESSORS 2 TIMEOUT 300)
  endif()
endif()

# rodsim's only MPI-dependent file also compiles without MPI (as on a machine without it, where
# rodsim is built with RODSIM_HAVE_MPI=0): compiled, not run.
if(TARGET rodsim)
  add_test(NAME RodsimMpiShardsCompileWithoutMpi
           COMMAND ${CMAKE_CXX_COMPILER} -std=c++20 -fsyntax-only -Wall -Wextra -Werror
                   -DRODSIM_HAVE_MPI=0 ${PROJECT_SOURCE_DIR}/apps/rodsim/mpi_shards.cc)
endif()

# rodsim on bad input: non-zero exit, a message naming file and key, no output file.
if(TARGET rodsim)
  function(rodsim_bad_input_test name scene)
    string(REPLACE ";" "|" expect "${ARGN}")
    add_test(NAME RodsimRejectsBadInput.${name}
             COMMAND ${CMAKE_COMMAND} -DRODSIM=$<TARGET_FILE:rodsim> -DSCENE=${scene}
                     "-DEXPECT=${expect}" -DOUTPUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/bad_input_${name}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/rodsim_bad_input_test.cmake)
  endfunction()
  # The same for bad command-line flags on the default scene: EXTRA is "arg|arg...".
  function(rodsim_bad_flags_test name extra)
    string(REPLACE ";" "|" expect "${ARGN}")
    add_test(NAME RodsimRejectsBadInput.${name}
             COMMAND ${CMAKE_COMMAND} -DRODSIM=$<TARGET_FILE:rodsim>
                     -DSCENE=${PROJECT_SOURCE_DIR}/scenes/bending_rod.json "-DEXPECT=${expect}"
                     "-DEXTRA=${extra}" -DOUTPUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/bad_input_${name}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/rodsim_bad_input_test.cmake)
  endfunction()
  set(data ${CMAKE_CURRENT_SOURCE_DIR}/data)
  rodsim_bad_input_test(missing_file ${data}/does_not_exist.json does_not_exist.json)
  rodsim_bad_input_test(malformed_json ${data}/malformed.json malformed.json "malformed JSON")
  rodsim_bad_input_test(negative_radius ${data}/negative_radius.json negative_radius.json
                        "rods[0].radius" "> 0")
  rodsim_bad_input_test(zero_segments ${data}/zero_segments.json "rods[0].segments")
  rodsim_bad_input_test(zero_time_step ${data}/zero_time_step.json time_step "> 0")
  rodsim_bad_input_test(wrong_type ${data}/wrong_type.json steps integer)
  rodsim_bad_input_test(unknown_key ${data}/unknown_key.json "rods[0].raduis" radius)
  # Bad contact options: the key and the allowed values are named, nothing is written.
  rodsim_bad_input_test(negative_ground_friction ${data}/negative_ground_friction.json
                        ground.friction ">= 0")
  rodsim_bad_input_test(zero_contact_sweeps ${data}/zero_contact_sweeps.json
                        rod_contacts.sweeps "[1, 100]")
  rodsim_bad_input_test(unknown_contact_projection ${data}/unknown_contact_projection.json
                        solver.contact_projection together alternating coupled)
  rodsim_bad_input_test(coupled_without_contacts ${data}/coupled_without_contacts.json
                        solver.contact_projection "needs contacts")
  # solver.contact_solver: a value that is not a solver, and contact_space where it cannot run
  # (bending_rod.json has no coupled contacts).
  rodsim_bad_flags_test(unknown_contact_solver "--contact-solver|pgs" --contact-solver
                        active_set contact_space)
  rodsim_bad_flags_test(contact_space_without_coupled "--contact-solver|contact_space"
                        solver.contact_solver coupled direct)
  # A model that does not fit the rod encoding (or does not load) is an error, not a silent zero.
  rodsim_bad_flags_test(mismatched_model "--model|${data}/not_a_rod_model.json"
                        --model "node_input_size is 12, the encoding needs 14")
  rodsim_bad_flags_test(missing_model "--model|${data}/no_such_model.json"
                        --model no_such_model.json)
  # A broken model file is printed with the file, the key and expected/found (gnn reports it by
  # status; rodsim's main prints it and exits non-zero).
  rodsim_bad_flags_test(model_with_wrong_shape "--model|${data}/model_with_wrong_shape.json"
                        "--model: " model_with_wrong_shape.json
                        "weights.blocks[0].edge_mlp[0].weight: expected shape 4x12, found 4x11")
  rodsim_bad_flags_test(malformed_model "--model|${data}/malformed.json"
                        "--model: " malformed.json "not valid JSON")
  # Every shipped model loads, fits the encoding and drives a finite, converging simulation
  # (CI never retrains; scripts/train_models.sh does).
  file(GLOB shipped_models ${PROJECT_SOURCE_DIR}/models/*.json)
  foreach(model ${shipped_models})
    get_filename_component(model_name ${model} NAME_WE)
    add_test(NAME RodsimRunsTheShippedModel.${model_name}
             COMMAND ${CMAKE_COMMAND} -DRODSIM=$<TARGET_FILE:rodsim>
                     -DSCENE=${PROJECT_SOURCE_DIR}/scenes/bending_rod.json -DMODEL=${model}
                     -DOUTPUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/shipped_${model_name}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/rodsim_shipped_model_test.cmake)
  endforeach()
  # The learned guess in every outer iteration (docs/learned_warm_start.md "Every outer
  # iteration"): a bad value and a missing model are refused; with "all" the summary line names
  # the network alone, with no classical guess for the later iterations ("later zero" otherwise).
  rodsim_bad_flags_test(bad_learned_outer_iterations
                        "--model|${PROJECT_SOURCE_DIR}/models/bending.json|--learned-outer-iterations|every"
                        --learned-outer-iterations "'every' is not one of first, all")
  rodsim_bad_flags_test(learned_outer_iterations_without_model "--learned-outer-iterations|all"
                        "--learned-outer-iterations needs --model")
  # The learned whole-step start (docs/learned_warm_start.md "The step's whole correction"): a
  # model of the other role is refused, naming its rod_encoding.target.
  rodsim_bad_flags_test(step_model_of_another_role
                        "--step-model|${PROJECT_SOURCE_DIR}/models/bending.json"
                        --step-model "rod_encoding.target: 'correction_to_projection'"
                        step_correction_to_previous)
  add_test(NAME RodsimServesEveryOuterIterationWithTheNetwork
           COMMAND rodsim simulate --scene ${PROJECT_SOURCE_DIR}/scenes/bending_rod.json --steps 5
                   --quiet --model ${PROJECT_SOURCE_DIR}/models/bending.json
                   --learned-outer-iterations all)
  set_tests_properties(RodsimServesEveryOuterIterationWithTheNetwork PROPERTIES
                       PASS_REGULAR_EXPRESSION "warm start learned\\(rod\\), [0-9]+ inner iterations")
  rodsim_bad_flags_test(zero_substeps "--substeps|0" --substeps "[1, 1000]")
  rodsim_bad_flags_test(negative_constraint_tolerance "--constraint-tolerance|-1"
                        --constraint-tolerance ">= 0")
  # Unconverged steps are reported (stderr, summary, trajectory), --strict makes them exit 3.
  add_test(NAME RodsimReportsUnconvergedStepsAndStrictFails
           COMMAND ${CMAKE_COMMAND} -DRODSIM=$<TARGET_FILE:rodsim>
                   -DSCENE=${PROJECT_SOURCE_DIR}/scenes/soft_rod_length.json
                   -DOUTPUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/convergence
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/rodsim_convergence_test.cmake)
  # The convergence study runs end to end (2 steps per case: a smoke test, the numbers in
  # docs/rod_simulator.md come from the default 50 or more).
  add_test(NAME RodsimSweepConvergenceTablesRun
           COMMAND rodsim sweep --table convergence --steps 2)
  set_tests_properties(RodsimSweepConvergenceTablesRun PROPERTIES
                       PASS_REGULAR_EXPRESSION "64 cases: K = 4 changes the length")
  # The scene accuracy-cost table runs end to end on a 28-segment tree (1 step per case, one
  # tolerance: a smoke test; docs/assemblies.md's net table comes from 20 steps, three).
  add_test(NAME RodsimSweepSceneTableRuns
           COMMAND rodsim sweep --table scene --scene ${data}/small_tree.json --steps 1
                   --tolerances 1e-3)
  set_tests_properties(RodsimSweepSceneTableRuns PROPERTIES
                       PASS_REGULAR_EXPRESSION "tree_ldlt, outer tolerance 1e-8 \\(reference\\).*gauss_seidel[^|]*\\| projection\\(4\\) \\| 1e-03")
  # The contact hard-case grid runs end to end on the shipped helix on the ground (2 ms of
  # simulated time: one or two steps per case, a smoke test; docs/contacts.md's table comes from
  # the default 1 s), and refuses a scene without contacts by name.
  add_test(NAME RodsimSweepContactHardCasesRun
           COMMAND rodsim sweep --table contact_hard_cases
                   --scene ${PROJECT_SOURCE_DIR}/scenes/helix_on_ground.json --duration 0.002)
  set_tests_properties(RodsimSweepContactHardCasesRun PROPERTIES
                       PASS_REGULAR_EXPRESSION "48 cases: the length held within 1e-3 in")
  add_test(NAME RodsimSweepContactHardCasesNeedContacts
           COMMAND rodsim sweep --table contact_hard_cases
                   --scene ${PROJECT_SOURCE_DIR}/scenes/bending_rod.json)
  set_tests_properties(RodsimSweepContactHardCasesNeedContacts PROPERTIES
                       PASS_REGULAR_EXPRESSION "bending_rod.json: the scene has no contacts")
  rodsim_bad_flags_test(combine_without_model "--combine-with|projection"
                        "--combine-with needs --model")
  # A bad model falls back to the scene's guess only when asked, with the reason on stderr.
  add_test(NAME RodsimFallsBackFromABadModelOnlyWhenAsked
           COMMAND rodsim simulate --scene ${PROJECT_SOURCE_DIR}/scenes/bending_rod.json --steps 2
                   --quiet --model ${data}/malformed.json --model-fallback
                   --summary ${CMAKE_CURRENT_BINARY_DIR}/fallback_summary.json)
  set_tests_properties(RodsimFallsBackFromABadModelOnlyWhenAsked PROPERTIES
                       PASS_REGULAR_EXPRESSION "malformed.json.*running with the scene's warm start")
  # The closing line names where the multipliers start when they start warm (it said only the
  # linear solves' guess, "warm start none", before).
  add_test(NAME RodsimSaysWhereTheMultipliersStart
           COMMAND rodsim simulate --scene ${PROJECT_SOURCE_DIR}/scenes/rod_on_rod.json --steps 2
                   --quiet --multiplier-warm-start all
                   --summary ${CMAKE_CURRENT_BINARY_DIR}/multiplier_start_summary.json)
  set_tests_properties(RodsimSaysWhereTheMultipliersStart PROPERTIES
                       PASS_REGULAR_EXPRESSION
                       "warm start none, multipliers from the previous step \\(all\\),")
  # rodsim evaluate runs a small study end to end with the shipped model (every guess, the
  # diagnostic pass included), and rejects an unknown study by name.
  add_test(NAME RodsimEvaluateRunsAHeldOutStudy
           COMMAND rodsim evaluate --study heldout --models ${PROJECT_SOURCE_DIR}/models/bending.json
                   --scenes 1 --steps 3 --tolerances 1e-3 --stopping per_step)
  # The whole-step rows (docs/learned_warm_start.md "The step's whole correction"): the
  # classical start and the oracle under both tolerance references run end to end, and a
  # per-iteration model is refused as a step start, naming its rod_encoding.target.
  add_test(NAME RodsimEvaluateRunsTheWholeStepRows
           COMMAND rodsim evaluate --study heldout --models ${PROJECT_SOURCE_DIR}/models/bending.json
                   --scenes 1 --steps 3 --tolerances 1e-3 --stopping per_step
                   --multiplier-warm-start all --step-oracle --tolerance-reference warm,cold)
  set_tests_properties(RodsimEvaluateRunsTheWholeStepRows PROPERTIES
                       PASS_REGULAR_EXPRESSION
                       "projection\\(4\\); tolerance of the cold start\\) \\| 4.00 \\|")
  add_test(NAME RodsimEvaluateRefusesAPerIterationModelAsAStepStart
           COMMAND rodsim evaluate --study heldout --models ${PROJECT_SOURCE_DIR}/models/bending.json
                   --step-models ${PROJECT_SOURCE_DIR}/models/bending.json)
  set_tests_properties(RodsimEvaluateRefusesAPerIterationModelAsAStepStart PROPERTIES
                       PASS_REGULAR_EXPRESSION
                       "--step-models: [^ ]*bending.json: rod_encoding.target: 'correction_to_projection'")
  # Trees as learning data and in the assembly study: generate takes --scenario tree (the
  # samples line names it), and the assemblies study runs every guess and the exact solver on a
  # held-out tree with the shipped tree model.
  add_test(NAME RodsimGeneratesTreeData
           COMMAND rodsim generate --scenario tree --trajectories 2 --steps 2 --threads 1
                   --encoding projection_correction --system-blocks --cg-tolerances 1e-3
                   --out ${CMAKE_CURRENT_BINARY_DIR}/tree_data.bin --quiet)
  set_tests_properties(RodsimGeneratesTreeData PROPERTIES
                       PASS_REGULAR_EXPRESSION "4 samples from 2 tree trajectories")
  add_test(NAME RodsimEvaluateRunsTheAssemblyStudy
           COMMAND rodsim evaluate --study assemblies --models ${PROJECT_SOURCE_DIR}/models/tree.json
                   --scenes 1 --steps 2 --tolerances 1e-3 --preconditioners jacobi)
  set_tests_properties(RodsimEvaluateRunsTheAssemblyStudy PROPERTIES
                       PASS_REGULAR_EXPRESSION "recycled space \\+ projection\\(4\\)")
  # Nets the same way: --scenario net (loops, exact targets from the block Cholesky) and the
  # study on a held-out net with the shipped net model.
  add_test(NAME RodsimGeneratesNetData
           COMMAND rodsim generate --scenario net --trajectories 2 --steps 2 --threads 1
                   --encoding projection_correction --system-blocks --cg-tolerances 1e-3
                   --out ${CMAKE_CURRENT_BINARY_DIR}/net_data.bin --quiet)
  set_tests_properties(RodsimGeneratesNetData PROPERTIES
                       PASS_REGULAR_EXPRESSION "4 samples from 2 net trajectories")
  add_test(NAME RodsimEvaluateRunsTheAssemblyStudyOnNets
           COMMAND rodsim evaluate --study assemblies --scenario net
                   --models ${PROJECT_SOURCE_DIR}/models/net.json
                   --scenes 1 --steps 2 --tolerances 1e-3 --preconditioners jacobi)
  set_tests_properties(RodsimEvaluateRunsTheAssemblyStudyOnNets PROPERTIES
                       PASS_REGULAR_EXPRESSION "learned [^|]*net.json \\+ recycled space")
  # rodsim train's architecture flags (the accuracy-time front trains other widths and depths,
  # docs/gnn.md) are checked before the data load: a bad value is named with its allowed range
  # even when the data file does not exist.
  function(rodsim_train_bad_architecture_test flag value range)
    add_test(NAME RodsimTrainRejectsABad.${flag}.${value}
             COMMAND rodsim train --data ${data}/does_not_exist.bin
                     --validation ${data}/does_not_exist.bin
                     --out ${CMAKE_CURRENT_BINARY_DIR}/bad_architecture_model.json
                     --${flag} ${value})
    # The range's brackets as '.': they would be a character class.
    set_tests_properties(RodsimTrainRejectsABad.${flag}.${value} PROPERTIES
                         PASS_REGULAR_EXPRESSION
                         "--${flag}: value '${value}' is not an integer in .${range}.")
  endfunction()
  rodsim_train_bad_architecture_test(width 0 "1, 1024")
  rodsim_train_bad_architecture_test(width 16.5 "1, 1024")
  rodsim_train_bad_architecture_test(blocks 17 "0, 16")
  rodsim_train_bad_architecture_test(layers 0 "1, 8")
  add_test(NAME RodsimEvaluateRejectsAnUnknownStudy
           COMMAND rodsim evaluate --study figure9)
  set_tests_properties(RodsimEvaluateRejectsAnUnknownStudy PROPERTIES
                       PASS_REGULAR_EXPRESSION "--study: .figure9. is not one of heldout")
  rodsim_bad_input_test(ceres_with_contacts ${data}/ceres_with_contacts.json
                        ceres_with_contacts.json "does not support contacts")
  # Assemblies: a connection naming a rod that does not exist; the shipped tree and net run a
  # few strict steps with the exact solver of their structure (named in the output line).
  rodsim_bad_input_test(bad_connection ${data}/bad_connection.json bad_connection.json
                        "connections[0].b.rod" "[0, 2)")
  add_test(NAME RodsimRunsTheShippedTree
           COMMAND rodsim simulate --scene ${PROJECT_SOURCE_DIR}/scenes/tree.json --steps 5
                   --strict)
  set_tests_properties(RodsimRunsTheShippedTree PROPERTIES PASS_REGULAR_EXPRESSION "tree_ldlt")
  # net.json at 3,040 segments takes about 70 ms per step; net_large.json (20,400 segments,
  # 0.2 s per step) is left to docs/assemblies.md's measurements, its model is built by
  # SceneTest.EveryShippedSceneLoadsAndBuildsAModel.
  add_test(NAME RodsimRunsTheShippedNet
           COMMAND rodsim simulate --scene ${PROJECT_SOURCE_DIR}/scenes/net.json --steps 3
                   --strict)
  set_tests_properties(RodsimRunsTheShippedNet PROPERTIES PASS_REGULAR_EXPRESSION
                       "block_cholesky")
  add_test(NAME RodsimRunsTheCeresStep
           COMMAND rodsim simulate --scene ${PROJECT_SOURCE_DIR}/scenes/bending_rod_ceres.json
                   --steps 10 --quiet
                   --summary ${CMAKE_CURRENT_BINARY_DIR}/ceres_step_summary.json)
  add_test(NAME RodsimWritesTheDocumentedSummaryTrajectoryAndPlot
           COMMAND ${CMAKE_COMMAND} -DRODSIM=$<TARGET_FILE:rodsim>
                   -DSCENE=${PROJECT_SOURCE_DIR}/scenes/bending_rod.json
                   -DOUTPUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/rodsim_outputs
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/rodsim_outputs_test.cmake)
endif()

# The rod network per rank with its halo (adapters/rod/petsc), under mpiexec with one and two
# ranks like the plugin's own tests (tests/petsc), with their main (PETSc initialised, a failure
# on either rank fails both). Only when the plugin is built.
if(TARGET rod_petsc AND TARGET rod)
  add_executable(rod_petsc_learned_guess_test rod_petsc_learned_guess_test.cc
                 ${PROJECT_SOURCE_DIR}/tests/petsc/petsc_test_main.cc)
  target_link_libraries(rod_petsc_learned_guess_test PRIVATE rod_petsc rod GTest::gtest warmstart_flags)
  foreach(ranks 1 2)
    if(ranks EQUAL 1)
      set(name RodPetscLearnedGuessTest.OneRank)
    else()
      set(name RodPetscLearnedGuessTest.TwoRanks)
    endif()
    add_test(NAME ${name}
             COMMAND ${WARMSTART_MPIEXEC} -n ${ranks} $<TARGET_FILE:rod_petsc_learned_guess_test>)
    set_tests_properties(${name} PROPERTIES
      ENVIRONMENT "${WARMSTART_MPI_TEST_ENVIRONMENT};WARMSTART_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      PROCESSORS ${ranks} TIMEOUT 300)
  endforeach()
endif()
