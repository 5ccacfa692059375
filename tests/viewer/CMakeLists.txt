# The viewer (docs/viewer.md): pages loaded in headless Chromium (check_viewer_page.mjs: a single
# rod, a contact scene, two runs side by side, 5,100 segments as lines and as prisms), rodsim view
# refusing bad input, and the plot plane flag. Tests that need the viewer or Chromium are skipped with the reason when missing.
if(NOT TARGET rodsim)
  return()
endif()
get_property(viewer_reason GLOBAL PROPERTY WARMSTART_VIEWER_MISSING_REASON)
set(data ${CMAKE_CURRENT_SOURCE_DIR}/data)

# In the browser: one test per kind of page, never two Chromiums at once.
foreach(pair "ASingleRod;single" "AContactScene;contact" "TwoRunsSideBySide;side_by_side"
             "FiveThousandSegmentsAsLinesOrAsPrisms;many")
  list(GET pair 0 name)
  list(GET pair 1 case)
  set(test ViewerInChromiumShows.${name})
  if(viewer_reason)
    add_test(NAME ${test} COMMAND sh -c "echo 'SKIP: the viewer was not built: ${viewer_reason}'; exit 77")
  else()
    add_test(NAME ${test}
             COMMAND ${WARMSTART_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/check_viewer_page.mjs --case ${case}
                     --rodsim $<TARGET_FILE:rodsim> --source-dir ${PROJECT_SOURCE_DIR}
                     --out ${CMAKE_CURRENT_BINARY_DIR}/${case})
  endif()
  set_tests_properties(${test} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180 RESOURCE_LOCK chromium)
endforeach()

# rodsim on small files: ARGS "a|b|..." with @OUT@ for the page.
function(rodsim_view_test name args)
  cmake_parse_arguments(ARG "REFUSED;NEEDS_VIEWER" "FRAMES" "EXPECT" ${ARGN})
  string(REPLACE ";" "|" expect "${ARG_EXPECT}")
  set(test ${name})
  if(ARG_NEEDS_VIEWER AND viewer_reason)
    add_test(NAME ${test} COMMAND sh -c "echo 'SKIP: the viewer was not built: ${viewer_reason}'; exit 77")
    set_tests_properties(${test} PROPERTIES SKIP_RETURN_CODE 77)
    return()
  endif()
  set(frames "")
  if(ARG_FRAMES)
    set(frames -DFRAMES=${ARG_FRAMES})
  endif()
  string(REPLACE "." "_" folder "${name}")
  add_test(NAME ${test}
           COMMAND ${CMAKE_COMMAND} -DRODSIM=$<TARGET_FILE:rodsim> "-DARGS=${args}"
                   -DOUTPUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/${folder} -DEXPECT_FAILURE=${ARG_REFUSED}
                   "-DEXPECT=${expect}" ${frames} -P ${CMAKE_CURRENT_SOURCE_DIR}/rodsim_view_test.cmake)
endfunction()

set(good ${data}/three_segments.json)
set(good_summary ${data}/three_segments_summary.json)
rodsim_view_test(RodsimViewWritesAPage.FromATrajectoryAndItsSummary
                 "view|--trajectory|${good}|--summary|${good_summary}|--out|@OUT@" NEEDS_VIEWER FRAMES 3)
rodsim_view_test(RodsimViewWritesAPage.WithEveryKthFrameAndTheLast
                 "view|--trajectory|${good}|--frame-every|2|--precision|float32|--out|@OUT@" NEEDS_VIEWER FRAMES 2)
rodsim_view_test(RodsimViewWritesAPage.OfTwoRunsOfOneScene
                 "view|--trajectory|${good},${data}/three_segments_zero_guess.json|--labels|a,b|--out|@OUT@"
                 NEEDS_VIEWER FRAMES 3)
rodsim_view_test(RodsimSimulateWritesItsViewPage
                 "simulate|--scene|${PROJECT_SOURCE_DIR}/scenes/bending_rod.json|--steps|3|--quiet|--view|@OUT@"
                 NEEDS_VIEWER FRAMES 4)
rodsim_view_test(RodsimViewRefuses.AMissingFile "view|--trajectory|${data}/no_such_file.json|--out|@OUT@"
                 REFUSED EXPECT no_such_file.json "cannot open")
rodsim_view_test(RodsimViewRefuses.MalformedJson "view|--trajectory|${data}/malformed.json|--out|@OUT@"
                 REFUSED EXPECT malformed.json "malformed JSON")
rodsim_view_test(RodsimViewRefuses.AWrongKeyType "view|--trajectory|${data}/wrong_type.json|--out|@OUT@"
                 REFUSED EXPECT wrong_type.json "time_step must be a number, got string")
rodsim_view_test(RodsimViewRefuses.AFrameWhoseSegmentsDisagreeWithRods
                 "view|--trajectory|${data}/segment_mismatch.json|--out|@OUT@"
                 REFUSED EXPECT segment_mismatch.json "frames[1].positions[0] has 2 entries, rods[0].segments = 3")
rodsim_view_test(RodsimViewRefuses.AFrameWhoseRodsDisagreeWithRods
                 "view|--trajectory|${data}/rod_count_mismatch.json|--out|@OUT@"
                 REFUSED EXPECT rod_count_mismatch.json "frames[0].positions has 2 rods, \"rods\" has 1")
rodsim_view_test(RodsimViewRefuses.ASummaryOfAnotherRun
                 "view|--trajectory|${good}|--summary|${data}/summary_of_five_steps.json|--out|@OUT@"
                 REFUSED EXPECT summary_of_five_steps.json "steps = 5" "not the summary of this run")
rodsim_view_test(RodsimViewRefuses.ASummarySeriesOfTheWrongLength
                 "view|--trajectory|${good}|--summary|${data}/summary_series_too_long.json|--out|@OUT@"
                 REFUSED EXPECT summary_series_too_long.json "series.inner_iterations has 3 entries, steps = 2")
rodsim_view_test(RodsimViewRefuses.RunsOfDifferentScenesSideBySide
                 "view|--trajectory|${good},${data}/four_segments.json|--out|@OUT@"
                 REFUSED EXPECT four_segments.json "rods[0] has 4 segments" "runs of different scenes")
rodsim_view_test(RodsimViewRefuses.RunsFromDifferentInitialStates
                 "view|--trajectory|${good},${data}/shifted_start.json|--out|@OUT@"
                 REFUSED EXPECT shifted_start.json "initial positions differ" "runs of different scenes")
rodsim_view_test(RodsimViewRefuses.FewerSummariesThanTrajectories
                 "view|--trajectory|${good},${data}/three_segments_zero_guess.json|--summary|${good_summary}|--out|@OUT@"
                 REFUSED EXPECT "--summary: 1 files for 2 trajectories")
rodsim_view_test(RodsimSimulateRefuses.AnUnknownPlotPlane
                 "simulate|--scene|${PROJECT_SOURCE_DIR}/scenes/bending_rod.json|--plot-plane|ab|--summary|@OUT@"
                 REFUSED EXPECT "--plot-plane: 'ab' is not one of xy, xz, yz")

# Side views that explain themselves (side_view_test.cmake): EXPECT and ABSENT are "|"-separated.
function(side_view_test name args)
  cmake_parse_arguments(ARG "" "" "EXPECT;ABSENT" ${ARGN})
  string(REPLACE ";" "|" expect "${ARG_EXPECT}")
  string(REPLACE ";" "|" absent "${ARG_ABSENT}")
  string(REPLACE "." "_" folder "${name}")
  add_test(NAME ${name}
           COMMAND ${CMAKE_COMMAND} -DRODSIM=$<TARGET_FILE:rodsim> "-DARGS=${args}"
                   -DOUTPUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/${folder} "-DEXPECT=${expect}"
                   "-DABSENT=${absent}" -P ${CMAKE_CURRENT_SOURCE_DIR}/side_view_test.cmake)
endfunction()
set(helix ${PROJECT_SOURCE_DIR}/scenes/helix_on_ground.json)
side_view_test(RodsimSideViewShows.AxesInMetresTheGroundLineATimeBarAndALegend
               "simulate|--scene|${helix}|--steps|20|--quiet|--plot|@OUT@"
               EXPECT "helix_on_ground.json: rods over time, x-y plane" "x (m)" "y (m)" "time (s)"
                      "rod centre line" "last instant" "ground (y = 0 m)"
               ABSENT "faces the viewer")
side_view_test(RodsimSideViewShows.TheChosenPlane
               "simulate|--scene|${helix}|--steps|20|--quiet|--plot-plane|xz|--plot|@OUT@"
               EXPECT "x-z plane" "x (m)" "z (m)" "time (s)" "ground: faces the viewer"
               ABSENT "y (m)" "ground (y = 0 m)")
side_view_test(RodsimSideViewShows.NoGroundWhereTheSceneHasNone
               "simulate|--scene|${PROJECT_SOURCE_DIR}/scenes/bending_rod.json|--steps|10|--quiet|--plot-plane|yz|--plot|@OUT@"
               EXPECT "y-z plane" "y (m)" "z (m)" "time (s)" "rod centre line"
               ABSENT "ground")
