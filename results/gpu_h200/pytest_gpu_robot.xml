<?xml version="1.0" encoding="utf-8"?><testsuites name="pytest tests"><testsuite name="pytest" errors="0" failures="4" skipped="1" tests="227" time="161.291" timestamp="2026-12-24T06:48:27.248631+00:00" hostname="vm"><testcase classname="tests.test_robot_decoders" name="test_single_frame_glitch_never_confirmed[cfg2]" time="1.153" /><testcase classname="tests.test_robot_control" name="test_command_map_from_json" time="0.005" /><testcase classname="tests.test_robot_rollouts" name="test_c_backend_matches_simulate" time="3.259" /><testcase classname="tests.test_robot_control" name="test_bad_inputs" time="0.031" /><testcase classname="tests.test_robot_control" name="test_controller_step_jax_matches_numpy" time="1.419" /><testcase classname="tests.test_robot_control" name="test_pen_down_touches_within_time_and_stays" time="0.824" /><testcase classname="tests.test_robot_control" name="test_contact_force_bounded_and_equal_to_spring" time="0.001" /><testcase classname="tests.test_robot_control" name="test_each_command_moves_the_ink[RIGHT-0-1]" time="0.001" /><testcase classname="tests.test_robot_control" name="test_each_command_moves_the_ink[FORWARD-1-1]" time="0.001" /><testcase classname="tests.test_robot_control" name="test_each_command_moves_the_ink[LEFT-0--1]" time="0.001" /><testcase classname="tests.test_robot_control" name="test_each_command_moves_the_ink[BACKWARD-1--1]" time="0.001" /><testcase classname="tests.test_robot_control" name="test_square_closes" time="0.001" /><testcase classname="tests.test_robot_control" name="test_pen_up_lifts_and_wipes" time="0.000" /><testcase classname="tests.test_robot_control" name="test_workspace_edge_stops_the_pen[RIGHT-0-1]" time="0.161" /><testcase classname="tests.test_robot_control" name="test_workspace_edge_stops_the_pen[BACKWARD-1--1]" time="0.167" /><testcase classname="tests.test_robot_decoders" name="test_single_frame_glitch_never_confirmed[cfg3]" time="0.149" /><testcase classname="tests.test_robot_control" name="test_motion_ignored_with_pen_up" time="0.044" /><testcase classname="tests.test_robot_control" name="test_transition_table" time="0.000" /><testcase classname="tests.test_robot_control" name="test_paper_mapping_uses_project_labels" time="0.000" /><testcase classname="tests.test_robot_control" name="test_label_stream_to_steps" time="0.103" /><testcase classname="tests.test_robot_decoders" name="test_single_frame_glitch_never_confirmed[cfg4]" time="0.130" /><testcase classname="tests.test_robot_scene" name="test_bad_scene_config[kw3]" time="0.001" /><testcase classname="tests.test_robot_scene" name="test_pen_board_contact_matches_geometry[-0.001-True]" time="0.006" /><testcase classname="tests.test_robot_scene" name="test_pen_board_contact_matches_geometry[0.003-False]" time="0.003" /><testcase classname="tests.test_robot_scene" name="test_ink_strokes_runs_and_wipe" time="0.091" /><testcase classname="tests.test_robot_server" name="test_loopback_square_through_a_lossy_network_matches_offline" time="18.011" /><testcase classname="tests.test_robot_decoders" name="test_cusum_run_length_and_refractory" time="0.501" /><testcase classname="tests.test_robot_control" name="test_vertical_board_directions" time="0.341" /><testcase classname="tests.test_robot_decoders" name="test_vote_equals_numpy_rule[2.0-0.5-7]" time="0.499" /><testcase classname="tests.test_robot_decoders" name="test_one_interface_jit_vmap_scan" time="2.493" /><testcase classname="tests.test_robot_decoders" name="test_vote_equals_numpy_rule[0.5-0.6-10]" time="0.465" /><testcase classname="tests.test_robot_decoders" name="test_vote_equals_numpy_rule[3.0-0.9-4]" time="0.470" /><testcase classname="tests.test_robot_decoders" name="test_vote_equals_numpy_rule[1.0-0.0-3]" time="0.489" /><testcase classname="tests.test_robot_rollouts" name="test_label_streams_inject_the_confusion" time="3.771" /><testcase classname="tests.test_robot_decoders" name="test_cusum_equals_float64_reference[5.0-2.0-0.0-0.5]" time="0.319" /><testcase classname="tests.test_robot_decoders" name="test_cusum_equals_float64_reference[3.0-1.0-0.2-0.0]" time="0.034" /><testcase classname="tests.test_robot_decoders" name="test_cusum_equals_float64_reference[8.0-3.0-0.5-1.0]" time="0.016" /><testcase classname="tests.test_robot_decoders" name="test_clean_step_confirmed_after_expected_frames" time="0.432" /><testcase classname="tests.test_robot_decoders" name="test_hmm_equals_float64_forward[cfg0]" time="0.380" /><testcase classname="tests.test_robot_decoders" name="test_single_frame_glitch_never_confirmed[cfg0]" time="0.196" /><testcase classname="tests.test_robot_decoders" name="test_single_frame_glitch_never_confirmed[cfg1]" time="0.137" /><testcase classname="tests.test_robot_decoders" name="test_hmm_equals_float64_forward[cfg1]" time="0.443" /><testcase classname="tests.test_robot_decoders" name="test_hmm_equals_float64_forward[cfg2]" time="0.013" /><testcase classname="tests.test_robot_decoders" name="test_hmm_long_sequence_near_zero_probabilities" time="0.399" /><testcase classname="tests.test_robot_decoders" name="test_hmm_confirmation_timing_by_hand" time="0.817" /><testcase classname="tests.test_robot_decoders" name="test_hmm_refractory_holds_a_flicker" time="0.191"><failure message="AssertionError: &#10;Arrays are not equal&#10;&#10;Mismatched elements: 1 / 50 (2%)&#10;Mismatch at index:&#10; [0]: 0 (ACTUAL), -1 (DESIRED)&#10;Max absolute difference among violations: 1&#10;Max relative difference among violations: 1.&#10; ACTUAL: array([0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,&#10;       0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0,&#10;       0, 0, 0, 0, 0, 0], dtype=int32)&#10; DESIRED: array([-1,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,&#10;        0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  1,  1,  1,  1,&#10;        1,  1,  1,  1,  1,  1,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0])">def test_hmm_refractory_holds_a_flicker():
        # one very confident wrong frame at 30 is confirmed (P(1) = 0.96 &gt;= 0.9); the way back to 0 is
        # held for the refractory time (1 s = 10 frames), so the flicker costs one command, not two
        # in quick succession; without it, class 0 is confirmed again two frames later
        labels = np.zeros(50, int)
        probs = _confident(labels, 3, top=0.9)
        probs[30] = [0.0005, 0.999, 0.0005]
        for refractory_s, back in ((1.0, 40), (0.0, 32)):
            cfg = D.HmmConfig(threshold=0.9, switch_rate_per_s=0.5, temperature=1.0, prob_floor=1e-3,
                              refractory_s=refractory_s)
            out = np.asarray(_decode(cfg, probs))
&gt;           np.testing.assert_array_equal(out, _hmm_reference(probs, cfg)[1])
E           AssertionError: 
E           Arrays are not equal
E           
E           Mismatched elements: 1 / 50 (2%)
E           Mismatch at index:
E            [0]: 0 (ACTUAL), -1 (DESIRED)
E           Max absolute difference among violations: 1
E           Max relative difference among violations: 1.
E            ACTUAL: array([0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
E                  0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0,
E                  0, 0, 0, 0, 0, 0], dtype=int32)
E            DESIRED: array([-1,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,
E                   0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0,  1,  1,  1,  1,
E                   1,  1,  1,  1,  1,  1,  0,  0,  0,  0,  0,  0,  0,  0,  0,  0])

tests/test_robot_decoders.py:293: AssertionError</failure></testcase><testcase classname="tests.test_robot_decoders" name="test_hmm_jit_vmap_decode_agree_with_step_loop" time="1.317" /><testcase classname="tests.test_robot_rollouts" name="test_command_metrics_hand_built" time="0.001" /><testcase classname="tests.test_robot_rollouts" name="test_noise_free_square_closes" time="29.898" /><testcase classname="tests.test_robot_decoders" name="test_bad_configs" time="0.231" /><testcase classname="tests.test_robot_server" name="test_silent_sender_holds_then_pauses_then_resumes_with_a_new_session" time="11.994" /><testcase classname="tests.test_sharding" name="test_the_train_command_reaches_train_group" time="23.672" /><testcase classname="tests.test_robot_server" name="test_cli_runs_headless_writes_its_outputs_and_refuses_bad_input" time="8.868" /><testcase classname="tests.test_robot_rollouts" name="test_backends_agree" time="24.431" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.augmenter.train]" time="0.197" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.augmenter.weights]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.anthropometry]" time="0.008" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.calibration]" time="0.015" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.dofs]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.fk]" time="0.003" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.limits]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.model]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.osim]" time="0.006" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.plot]" time="0.004" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.rotations]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.scaling]" time="0.006" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.segment_frames]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.topology]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.camera]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.camera.checkerboard]" time="0.007" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.camera.io]" time="0.014" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.camera.model]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.camera.opencv_io]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.camera.world]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.chunks]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.cli]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands._world]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.augment]" time="0.003" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.augmenter]" time="0.003" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.body]" time="0.003" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.calibrate]" time="0.005" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.dataset]" time="0.003" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.demo]" time="0.002" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.evaluate]" time="0.002" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.ik]" time="0.003" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.live]" time="0.007" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.pose]" time="0.002" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.robot]" time="0.004" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.run]" time="0.005" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.synth]" time="0.002" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.train]" time="0.003" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.triangulate]" time="0.005" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.udp]" time="0.002" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.consistency]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.consistency.config]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.consistency.stream]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.consistency.swaps]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.conventions]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.config]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.drawing]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.figures]" time="0.010" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.movie]" time="0.007" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.perception]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.report]" time="0.004" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.run]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.session]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.devices]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.errors]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.ik]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.ik.jacobian]" time="0.003" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.ik.joints]" time="0.022" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.ik.lm]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.ik.run]" time="0.010" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.ik.solve]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.interrupts]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.csv]" time="0.005" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.mot]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.npz]" time="0.002" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.openpose_json]" time="0.007" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.skeleton_concat]" time="0.013" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.skeleton_import]" time="0.014" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.skeleton_labels]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.skeleton_streams]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.skeleton_text]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.trc]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.udp]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.paths]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.derived]" time="0.008" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.fused]" time="0.016" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.live]" time="0.006" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.offline]" time="0.003" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.outputs]" time="0.004" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.recognition_data]" time="0.009" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.recognize]" time="0.005" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.skeleton_derived]" time="0.002" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.state]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.viewpoint]" time="0.005" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.blazepose]" time="0.006" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.blazepose_models]" time="0.004" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.estimate]" time="0.002" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.overlay]" time="0.002" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.rtmpose]" time="0.005" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.run]" time="0.002" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.sheet]" time="0.002" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.video]" time="0.004" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.precision]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.checkpoint]" time="0.005" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.data]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.features]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.losses]" time="0.007" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.metrics]" time="0.010" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.model]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.train]" time="0.009" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.vote]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.commands]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.control]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.decoders]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.ink]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.rollouts]" time="0.000" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.scene]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.server]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.trials]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.safe_io]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.skeletons]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.actions]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.files]" time="0.080" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.genbody]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.gestures]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.motions]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.noise]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.render]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.rigs]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.sessions]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.splits]" time="0.002" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.trajectory]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.viewpoint]" time="0.002" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.triangulation]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.validate]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.wheels]" time="0.125" /><testcase classname="tests.test_robot_rollouts" name="test_bad_inputs" time="0.158" /><testcase classname="tests.test_robot_scene" name="test_forward_kinematics_match_menagerie" time="0.072" /><testcase classname="tests.test_robot_scene" name="test_joints_inertias_and_torque_limits_match_menagerie" time="0.004" /><testcase classname="tests.test_robot_scene" name="test_packaged_model_needs_no_data" time="0.004" /><testcase classname="tests.test_robot_scene" name="test_only_pen_tip_and_board_collide" time="0.000" /><testcase classname="tests.test_robot_scene" name="test_scene_config_moves_board_and_pen" time="0.005" /><testcase classname="tests.test_robot_scene" name="test_default_board_frame" time="0.001" /><testcase classname="tests.test_robot_scene" name="test_bad_scene_config[kw0]" time="0.001" /><testcase classname="tests.test_robot_scene" name="test_bad_scene_config[kw1]" time="0.001" /><testcase classname="tests.test_robot_scene" name="test_bad_scene_config[kw2]" time="0.117" /><testcase classname="tests.test_robot_server" name="test_humar_live_feeds_the_robot_server" time="0.019"><skipped type="pytest.skip" message="real data file not found: /work/main/.gpu/data1/pose2sim_demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/pose/cam01_json">/work/main/tests/conftest.py:62: real data file not found: /work/main/.gpu/data1/pose2sim_demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/pose/cam01_json</skipped></testcase><testcase classname="tests.test_robot_server" name="test_ctrl_c_stops_cleanly_writes_the_outputs_and_prints_the_summary" time="0.229"><failure message="FileNotFoundError: [Errno 2] No such file or directory: 'humar'">tmp_path = PosixPath('/tmp/pytest-of-root/pytest-0/popen-gw2/test_ctrl_c_stops_cleanly_writ0')

    def test_ctrl_c_stops_cleanly_writes_the_outputs_and_prints_the_summary(tmp_path):
        log = tmp_path / "ctrl_c.csv"
        env = dict(os.environ, PYTHONUNBUFFERED="1")
&gt;       proc = subprocess.Popen(["humar", "robot", "--udp-port", "0", "--log", str(log), "--quiet"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, env=env)

tests/test_robot_server.py:355: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 
/usr/lib/python3.12/subprocess.py:1026: in __init__
    self._execute_child(args, executable, preexec_fn, close_fds,
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

self = &lt;Popen: returncode: 255 args: ['humar', 'robot', '--udp-port', '0', '--log',...&gt;
args = ['humar', 'robot', '--udp-port', '0', '--log', '/tmp/pytest-of-root/pytest-0/popen-gw2/test_ctrl_c_stops_cleanly_writ0/ctrl_c.csv', ...]
executable = b'humar', preexec_fn = None, close_fds = True, pass_fds = ()
cwd = None
env = {'IS_SANDBOX': 'yes', 'NV_LIBCUBLAS_VERSION': '13.1.0.3-1', 'NVIDIA_VISIBLE_DEVICES': '0', 'OMPI_MCA_btl_vader_single_copy_mechanism': 'none', ...}
startupinfo = None, creationflags = 0, shell = False, p2cread = -1
p2cwrite = -1, c2pread = 55, c2pwrite = 58, errread = 59, errwrite = 60
restore_signals = True, gid = None, gids = None, uid = None, umask = -1
start_new_session = False, process_group = -1

    def _execute_child(self, args, executable, preexec_fn, close_fds,
                       pass_fds, cwd, env,
                       startupinfo, creationflags, shell,
                       p2cread, p2cwrite,
                       c2pread, c2pwrite,
                       errread, errwrite,
                       restore_signals,
                       gid, gids, uid, umask,
                       start_new_session, process_group):
        """Execute program (POSIX version)"""
    
        if isinstance(args, (str, bytes)):
            args = [args]
        elif isinstance(args, os.PathLike):
            if shell:
                raise TypeError('path-like args is not allowed when '
                                'shell is true')
            args = [args]
        else:
            args = list(args)
    
        if shell:
            # On Android the default shell is at '/system/bin/sh'.
            unix_shell = ('/system/bin/sh' if
                      hasattr(sys, 'getandroidapilevel') else '/bin/sh')
            args = [unix_shell, "-c"] + args
            if executable:
                args[0] = executable
    
        if executable is None:
            executable = args[0]
    
        sys.audit("subprocess.Popen", executable, args, cwd, env)
    
        if (_USE_POSIX_SPAWN
                and os.path.dirname(executable)
                and preexec_fn is None
                and not close_fds
                and not pass_fds
                and cwd is None
                and (p2cread == -1 or p2cread &gt; 2)
                and (c2pwrite == -1 or c2pwrite &gt; 2)
                and (errwrite == -1 or errwrite &gt; 2)
                and not start_new_session
                and process_group == -1
                and gid is None
                and gids is None
                and uid is None
                and umask &lt; 0):
            self._posix_spawn(args, executable, env, restore_signals,
                              p2cread, p2cwrite,
                              c2pread, c2pwrite,
                              errread, errwrite)
            return
    
        orig_executable = executable
    
        # For transferring possible exec failure from child to parent.
        # Data format: "exception name:hex errno:description"
        # Pickle is not used; it is complex and involves memory allocation.
        errpipe_read, errpipe_write = os.pipe()
        # errpipe_write must not be in the standard io 0, 1, or 2 fd range.
        low_fds_to_close = []
        while errpipe_write &lt; 3:
            low_fds_to_close.append(errpipe_write)
            errpipe_write = os.dup(errpipe_write)
        for low_fd in low_fds_to_close:
            os.close(low_fd)
        try:
            try:
                # We must avoid complex work that could involve
                # malloc or free in the child process to avoid
                # potential deadlocks, thus we do all this here.
                # and pass it to fork_exec()
    
                if env is not None:
                    env_list = []
                    for k, v in env.items():
                        k = os.fsencode(k)
                        if b'=' in k:
                            raise ValueError("illegal environment variable name")
                        env_list.append(k + b'=' + os.fsencode(v))
                else:
                    env_list = None  # Use execv instead of execve.
                executable = os.fsencode(executable)
                if os.path.dirname(executable):
                    executable_list = (executable,)
                else:
                    # This matches the behavior of os._execvpe().
                    executable_list = tuple(
                        os.path.join(os.fsencode(dir), executable)
                        for dir in os.get_exec_path(env))
                fds_to_keep = set(pass_fds)
                fds_to_keep.add(errpipe_write)
                self.pid = _fork_exec(
                        args, executable_list,
                        close_fds, tuple(sorted(map(int, fds_to_keep))),
                        cwd, env_list,
                        p2cread, p2cwrite, c2pread, c2pwrite,
                        errread, errwrite,
                        errpipe_read, errpipe_write,
                        restore_signals, start_new_session,
                        process_group, gid, gids, uid, umask,
                        preexec_fn, _USE_VFORK)
                self._child_created = True
            finally:
                # be sure the FD is closed no matter what
                os.close(errpipe_write)
    
            self._close_pipe_fds(p2cread, p2cwrite,
                                 c2pread, c2pwrite,
                                 errread, errwrite)
    
            # Wait for exec to fail or succeed; possibly raising an
            # exception (limited in size)
            errpipe_data = bytearray()
            while True:
                part = os.read(errpipe_read, 50000)
                errpipe_data += part
                if not part or len(errpipe_data) &gt; 50000:
                    break
        finally:
            # be sure the FD is closed no matter what
            os.close(errpipe_read)
    
        if errpipe_data:
            try:
                pid, sts = os.waitpid(self.pid, 0)
                if pid == self.pid:
                    self._handle_exitstatus(sts)
                else:
                    self.returncode = sys.maxsize
            except ChildProcessError:
                pass
    
            try:
                exception_name, hex_errno, err_msg = (
                        errpipe_data.split(b':', 2))
                # The encoding here should match the encoding
                # written in by the subprocess implementations
                # like _posixsubprocess
                err_msg = err_msg.decode()
            except ValueError:
                exception_name = b'SubprocessError'
                hex_errno = b'0'
                err_msg = 'Bad exception data from child: {!r}'.format(
                              bytes(errpipe_data))
            child_exception_type = getattr(
                    builtins, exception_name.decode('ascii'),
                    SubprocessError)
            if issubclass(child_exception_type, OSError) and hex_errno:
                errno_num = int(hex_errno, 16)
                if err_msg == "noexec:chdir":
                    err_msg = ""
                    # The error must be from chdir(cwd).
                    err_filename = cwd
                elif err_msg == "noexec":
                    err_msg = ""
                    err_filename = None
                else:
                    err_filename = orig_executable
                if errno_num != 0:
                    err_msg = os.strerror(errno_num)
                if err_filename is not None:
&gt;                   raise child_exception_type(errno_num, err_msg, err_filename)
E                   FileNotFoundError: [Errno 2] No such file or directory: 'humar'

/usr/lib/python3.12/subprocess.py:1955: FileNotFoundError</failure></testcase><testcase classname="tests.test_sharding" name="test_sharded_fused_streams_equal_one_device" time="66.866" /><testcase classname="tests.test_demo" name="test_demo_writes_valid_files" time="82.504"><failure message="FileNotFoundError: [Errno 2] No such file or directory: '/tmp/pytest-of-root/pytest-0/popen-gw2/demo0/robot.gif'">demo_out = PosixPath('/tmp/pytest-of-root/pytest-0/popen-gw2/demo0')

    def test_demo_writes_valid_files(demo_out):
        import imageio.v2 as imageio
        from PIL import Image
    
        m = json.loads((demo_out / "demo_metrics.json").read_text())
        n = m["frames"]
        assert n == 160 and m["session"]["duration_s"] == pytest.approx(16.0)
        assert m["calibration_window"][0] == 0 and m["calibration_window"][1] == 15  # 1.5 s of the standing start
&gt;       frames = list(imageio.get_reader(demo_out / "robot.gif"))
                      ^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^

tests/test_demo.py:36: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 
/tmp/site/imageio/v2.py:290: in get_reader
    image_file = imopen(uri, "r" + mode, **imopen_args)
                 ^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
/tmp/site/imageio/core/imopen.py:113: in imopen
    request = Request(uri, io_mode, format_hint=format_hint, extension=extension)
              ^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
/tmp/site/imageio/core/request.py:251: in __init__
    self._parse_uri(uri)
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

self = &lt;imageio.core.request.Request object at 0x7f15e45affe0&gt;
uri = PosixPath('/tmp/pytest-of-root/pytest-0/popen-gw2/demo0/robot.gif')

    def _parse_uri(self, uri):
        """Try to figure our what we were given"""
        is_read_request = self.mode.io_mode is IOMode.read
        is_write_request = self.mode.io_mode is IOMode.write
    
        if isinstance(uri, str):
            # Explicit
            if uri.startswith("imageio:"):
                if is_write_request:
                    raise RuntimeError("Cannot write to the standard images.")
                fn = uri.split(":", 1)[-1].lower()
                fn, _, zip_part = fn.partition(".zip/")
                if zip_part:
                    fn += ".zip"
                if fn not in EXAMPLE_IMAGES:
                    raise ValueError("Unknown standard image %r." % fn)
                self._uri_type = URI_FILENAME
                self._filename = get_remote_file("images/" + fn, auto=True)
                if zip_part:
                    self._filename += "/" + zip_part
            elif uri.startswith("http://") or uri.startswith("https://"):
                self._uri_type = URI_HTTP
                self._filename = uri
            elif uri.startswith("ftp://") or uri.startswith("ftps://"):
                self._uri_type = URI_FTP
                self._filename = uri
            elif uri.startswith("file://"):
                self._uri_type = URI_FILENAME
                self._filename = uri[7:]
            elif uri.startswith(SPECIAL_READ_URIS) and is_read_request:
                self._uri_type = URI_BYTES
                self._filename = uri
            elif uri.startswith(RETURN_BYTES) and is_write_request:
                self._uri_type = URI_BYTES
                self._filename = uri
            else:
                self._uri_type = URI_FILENAME
                self._filename = uri
    
        elif isinstance(uri, memoryview) and is_read_request:
            self._uri_type = URI_BYTES
            self._filename = "&lt;bytes&gt;"
            self._bytes = uri.tobytes()
        elif isinstance(uri, bytes) and is_read_request:
            self._uri_type = URI_BYTES
            self._filename = "&lt;bytes&gt;"
            self._bytes = uri
        elif isinstance(uri, Path):
            self._uri_type = URI_FILENAME
            self._filename = str(uri)
        # Files
        elif is_read_request:
            if hasattr(uri, "read") and hasattr(uri, "close"):
                self._uri_type = URI_FILE
                self._filename = "&lt;file&gt;"
                self._file = uri  # Data must be read from here
        elif is_write_request:
            if hasattr(uri, "write") and hasattr(uri, "close"):
                self._uri_type = URI_FILE
                self._filename = "&lt;file&gt;"
                self._file = uri  # Data must be written here
    
        # Expand user dir
        if self._uri_type == URI_FILENAME and self._filename.startswith("~"):
            self._filename = os.path.expanduser(self._filename)
    
        # Check if a zipfile
        if self._uri_type == URI_FILENAME:
            # Search for zip extension followed by a path separator
            for needle in [".zip/", ".zip\\"]:
                zip_i = self._filename.lower().find(needle)
                if zip_i &gt; 0:
                    zip_i += 4
                    zip_path = self._filename[:zip_i]
                    if os.path.isdir(zip_path):
                        pass  # is an existing dir (see #548)
                    elif is_write_request or os.path.isfile(zip_path):
                        self._uri_type = URI_ZIPPED
                        self._filename_zip = (
                            zip_path,
                            self._filename[zip_i:].lstrip("/\\"),
                        )
                        break
    
        # Check if we could read it
        if self._uri_type is None:
            uri_r = repr(uri)
            if len(uri_r) &gt; 60:
                uri_r = uri_r[:57] + "..."
            raise IOError("Cannot understand given URI: %s." % uri_r)
    
        # Check if this is supported
        noWriting = [URI_HTTP, URI_FTP]
        if is_write_request and self._uri_type in noWriting:
            raise IOError("imageio does not support writing to http/ftp.")
    
        # Deprecated way to load standard images, give a sensible error message
        if is_read_request and self._uri_type in [URI_FILENAME, URI_ZIPPED]:
            fn = self._filename
            if self._filename_zip:
                fn = self._filename_zip[0]
            if (not os.path.exists(fn)) and (fn in EXAMPLE_IMAGES):
                raise IOError(
                    "No such file: %r. This file looks like one of "
                    "the standard images, but from imageio 2.1, "
                    "standard images have to be specified using "
                    '"imageio:%s".' % (fn, fn)
                )
    
        # Make filename absolute
        if self._uri_type in [URI_FILENAME, URI_ZIPPED]:
            if self._filename_zip:
                self._filename_zip = (
                    os.path.abspath(self._filename_zip[0]),
                    self._filename_zip[1],
                )
            else:
                self._filename = os.path.abspath(self._filename)
    
        # Check whether file name is valid
        if self._uri_type in [URI_FILENAME, URI_ZIPPED]:
            fn = self._filename
            if self._filename_zip:
                fn = self._filename_zip[0]
            if is_read_request:
                # Reading: check that the file exists (but is allowed a dir)
                if not os.path.exists(fn):
&gt;                   raise FileNotFoundError(
                        errno.ENOENT, "No such file or directory", fn
                    )
E                   FileNotFoundError: [Errno 2] No such file or directory: '/tmp/pytest-of-root/pytest-0/popen-gw2/demo0/robot.gif'

/tmp/site/imageio/core/request.py:411: FileNotFoundError</failure></testcase><testcase classname="tests.test_demo" name="test_demo_metrics_tell_the_whole_story" time="0.001"><failure message="TypeError: '&lt;' not supported between instances of 'NoneType' and 'float'">demo_out = PosixPath('/tmp/pytest-of-root/pytest-0/popen-gw2/demo0')

    def test_demo_metrics_tell_the_whole_story(demo_out):
        m = json.loads((demo_out / "demo_metrics.json").read_text())
        assert {"config", "subject", "session", "stages", "recognition", "robot", "timings_s"} &lt;= set(m)
        assert [c["command"] for c in m["session"]["cues"]] == ["NONE", "PEN_DOWN", "RIGHT", "FORWARD", "LEFT", "BACKWARD",
                                                                "PAUSE", "PEN_UP"]
        # stage errors: a 30 cm baseline at ~3 m with a few px of detector noise (measured median 40 mm,
        # 98 % triangulated; whole-chain joint angles 17 deg; bounds = measured + ~25 %)
        s = m["stages"]
        assert s["triangulation"]["valid_fraction"] &gt; 0.9 and 20.0 &lt; s["triangulation"]["median_mm"] &lt; 50.0
        assert s["ik_joint_angle_rmse_deg_mean"] &lt; 21.0
        # recognition is reported per group, honestly: accuracies are fractions, per class present
        r = m["recognition"]
        for g in ("lower", "upper"):
            assert 0.0 &lt;= r["groups"][g]["frame_acc"] &lt;= 1.0 and 0.0 &lt;= r["groups"][g]["voted_acc"] &lt;= 1.0
            assert r["groups"][g]["frames"] == m["frames"]
        assert set(r["groups"]["lower"]["per_class"]) &gt;= {"standing", "sitting down", "sitting"}
        assert set(r["groups"]["upper"]["per_class"]) &gt;= {"left arm picking", "come sign two arms", "right arm picking",
                                                          "two arms picking", "stop sign"}
        # the fused step's own vote equals robot.decoders' vote buffer on the same 10 Hz frames
        assert all(r["fused_vote_equals_decoder_vote"].values())
        runs = m["robot"]["runs"]
        assert set(runs) == {"recognised/vote", "recognised/cusum", "true/vote", "true/cusum"}
        for k, d in runs.items():
            assert {"emitted", "latency_s", "late", "never_sent", "spurious", "square_drawn", "closure_mm"} &lt;= set(d), k
        # a perfect recogniser: every side's command is sent and the square closes. What opens it is the
        # subject's reaction delays (SD 0.12 s per cue), each side lasting speed x their difference
        # (50 mm/s: 0.1 s = 5 mm); the decoders' latency is constant on clean labels and cancels. Measured
        # 5.1 mm closure, 4.5 mm corners for both decoders (seed 0); bounds 12 / 10 mm.
        for dec in ("vote", "cusum"):
            d = runs[f"true/{dec}"]
            assert d["square_drawn"] and d["spurious"] == 0, d
            assert d["closure_mm"] &lt; 12.0 and d["corner_mm"] &lt; 10.0, d
        # the CUSUM's latency on clean labels is lower than the paper's vote buffer (0.6 vs 1.3 s measured)
        assert runs["true/cusum"]["median_latency_s"] &lt; runs["true/vote"]["median_latency_s"]
        # the rendered run (control.simulate) is the batched rollout's world (float64 vs float32 controller)
&gt;       assert m["robot"]["gif_vs_rollout_mm"] &lt; 0.5
               ^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
E       TypeError: '&lt;' not supported between instances of 'NoneType' and 'float'

tests/test_demo.py:91: TypeError</failure></testcase><testcase classname="tests.test_demo" name="test_bad_options_are_refused_before_any_work[argv0---rate-hz must be a multiple of the recogniser's 10 Hz]" time="0.010" /><testcase classname="tests.test_demo" name="test_bad_options_are_refused_before_any_work[argv1---rate-hz must be a frame rate in [10, 60] Hz]" time="0.013" /><testcase classname="tests.test_demo" name="test_bad_options_are_refused_before_any_work[argv2---duration-s must be in [12, 600]]" time="0.017" /><testcase classname="tests.test_demo" name="test_bad_options_are_refused_before_any_work[argv3---fps must be in [1, 30]]" time="0.018" /><testcase classname="tests.test_demo" name="test_bad_options_are_refused_before_any_work[argv4---fps must be a finite number]" time="0.015" /><testcase classname="tests.test_demo" name="test_bad_options_are_refused_before_any_work[argv5---seed must be a whole number]" time="0.014" /><testcase classname="tests.test_demo" name="test_scripted_plan_follows_the_cues_with_the_grammar" time="0.818" /><testcase classname="tests.test_sharding" name="test_sharded_mjx_rollouts_equal_one_device" time="39.745" /><testcase classname="tests.test_sharding" name="test_device_counts_and_refusals" time="0.001" /><testcase classname="tests.test_sharding" name="test_pad_to_multiple_repeats_the_last_entry" time="0.001" /><testcase classname="tests.test_sharding" name="test_train_with_more_devices_than_present_is_one_error" time="0.027" /><testcase classname="tests.test_sharding" name="test_distributed_single_process_is_call_safe" time="0.133" /><testcase classname="tests.test_layout" name="test_every_group_has_a_layer" time="0.013" /><testcase classname="tests.test_layout" name="test_nothing_imports_upward" time="0.573" /><testcase classname="tests.test_layout" name="test_module_level_imports_have_no_cycle" time="0.569" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.augmenter]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.augmenter.net]" time="0.403" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.augmenter.spec]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.augmenter.stream]" time="0.244" /><testcase classname="tests.test_sharding" name="test_sharded_training_gives_one_devices_loss_curve[2]" time="29.804" /><testcase classname="tests.test_sharding" name="test_sharded_training_gives_one_devices_loss_curve[8]" time="0.002" /><testcase classname="tests.test_sharding" name="test_training_really_runs_sharded[2]" time="0.001" /><testcase classname="tests.test_sharding" name="test_training_really_runs_sharded[8]" time="0.001" /><testcase classname="tests.test_sharding" name="test_training_refuses_what_does_not_split" time="0.202" /></testsuite></testsuites>