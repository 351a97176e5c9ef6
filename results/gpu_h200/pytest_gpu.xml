<?xml version="1.0" encoding="utf-8"?><testsuites name="pytest tests"><testsuite name="pytest" errors="8" failures="13" skipped="11" tests="541" time="516.732" timestamp="2026-12-24T06:51:26.978924+00:00" hostname="vm"><testcase classname="tests.test_body_frames_opensim" name="test_analytic_angles_follow_opensim_on_the_pose2sim_demo" time="11.808" /><testcase classname="tests.test_bad_input" name="test_up_axis_contradicting_the_markers_is_refused[ik]" time="0.084" /><testcase classname="tests.test_augmenter" name="test_yup_world_permutation_is_the_stated_rotation" time="1.504" /><testcase classname="tests.test_blazepose" name="test_anchors_decoding_nms_and_roi_closed_forms" time="0.021" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[body_q_range]" time="0.649" /><testcase classname="tests.test_blazepose" name="test_halpe26_map_takes_derives_and_flags_missing" time="0.002" /><testcase classname="tests.test_bad_input" name="test_up_axis_contradicting_the_markers_is_refused[augment]" time="1.311" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[body_q_nan]" time="0.021" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[body_q_root]" time="0.022" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[body_height_nan]" time="0.019" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[calib_square_nan]" time="0.020" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[calib_corners]" time="0.015" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[synth_seed]" time="0.021" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[demo_seed]" time="0.035" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[argparse_int]" time="0.017" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[body_format]" time="0.020" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[train_epochs]" time="0.022" /><testcase classname="tests.test_bad_input" name="test_pose_folder_mistakes_are_refused" time="4.627" /><testcase classname="tests.test_augmenter_rate" name="test_missing_frame_interpolates_from_the_last_valid_one" time="4.467" /><testcase classname="tests.test_bad_input" name="test_body_plot_static_up_axis_is_verified" time="0.742" /><testcase classname="tests.test_augmenter" name="test_marker_names_agree_with_pose2sim_and_body_model" time="0.011" /><testcase classname="tests.test_augmenter" name="test_parity_with_onnxruntime[demo]" time="2.622" /><testcase classname="tests.test_bad_input" name="test_frame_ranges[0:10-expect0]" time="0.001" /><testcase classname="tests.test_bad_input" name="test_frame_ranges[:4-expect1]" time="0.001" /><testcase classname="tests.test_bad_input" name="test_frame_ranges[3:-expect2]" time="0.001" /><testcase classname="tests.test_bad_input" name="test_frame_ranges[3-5-must look like START:STOP]" time="0.001" /><testcase classname="tests.test_bad_input" name="test_frame_ranges[5:5-is empty]" time="0.001" /><testcase classname="tests.test_bad_input" name="test_frame_ranges[4:2-is empty]" time="0.001" /><testcase classname="tests.test_bad_input" name="test_frame_ranges[8:12-outside the file's 10]" time="0.001" /><testcase classname="tests.test_bad_input" name="test_frame_ranges[-1:3-outside the file's 10]" time="0.001" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[ik_iterations]" time="0.019" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[ik_negative_weight]" time="0.015" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[ik_nan_weight]" time="0.015" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[augment_window]" time="0.021" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[synth_subjects]" time="0.020" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[synth_duration_huge]" time="0.017" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[synth_duration_nan]" time="0.019" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[synth_total_frames]" time="0.018" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[synth_rate_nan]" time="0.022" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[synth_rate_range]" time="0.019" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[demo_rate_range]" time="0.039" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[demo_duration_nan]" time="0.017" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[demo_duration_huge]" time="0.017" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[triangulate_rate_nan]" time="0.014" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[triangulate_rate_zero]" time="0.019" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[triangulate_threshold]" time="0.020" /><testcase classname="tests.test_bad_input" name="test_out_of_range_options_are_refused_before_any_work[triangulate_refine]" time="0.213" /><testcase classname="tests.test_cli" name="test_subcommand_help[eval]" time="0.017" /><testcase classname="tests.test_cli" name="test_subcommand_help[pose]" time="0.017" /><testcase classname="tests.test_cli" name="test_subcommand_help[run]" time="0.019" /><testcase classname="tests.test_cli" name="test_subcommand_help[live]" time="0.020" /><testcase classname="tests.test_cli" name="test_subcommand_help[udp]" time="0.016" /><testcase classname="tests.test_cli" name="test_subcommand_help[robot]" time="0.017" /><testcase classname="tests.test_cli" name="test_help_does_not_import_jax" time="0.611" /><testcase classname="tests.test_cli" name="test_console_script_installed" time="0.184"><failure message="FileNotFoundError: [Errno 2] No such file or directory: 'humar'">def test_console_script_installed():
&gt;       out = subprocess.run(["humar", "--version"], capture_output=True, text=True)
              ^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^

tests/test_cli.py:35: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 
/usr/lib/python3.12/subprocess.py:548: in run
    with Popen(*popenargs, **kwargs) as process:
         ^^^^^^^^^^^^^^^^^^^^^^^^^^^
/usr/lib/python3.12/subprocess.py:1026: in __init__
    self._execute_child(args, executable, preexec_fn, close_fds,
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

self = &lt;Popen: returncode: 255 args: ['humar', '--version']&gt;
args = ['humar', '--version'], executable = b'humar', preexec_fn = None
close_fds = True, pass_fds = (), cwd = None, env = None, startupinfo = None
creationflags = 0, shell = False, p2cread = -1, p2cwrite = -1, c2pread = 55
c2pwrite = 56, errread = 57, errwrite = 58, restore_signals = True, gid = None
gids = None, uid = None, umask = -1, start_new_session = False
process_group = -1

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

/usr/lib/python3.12/subprocess.py:1955: FileNotFoundError</failure></testcase><testcase classname="tests.test_augmenter" name="test_parity_with_onnxruntime[walk]" time="1.203" /><testcase classname="tests.test_consistency" name="test_labelling_search_equals_brute_force_numpy" time="21.550" /><testcase classname="tests.test_augmenter_rate" name="test_adapted_step_is_causal" time="1.336" /><testcase classname="tests.test_augmenter" name="test_streaming_equals_sequence_and_batches" time="9.702" /><testcase classname="tests.test_bad_input" name="test_world_from_camera_options_are_checked[extra0---floor must be the camera's height above the floor in [0.01, 50] m, got 0.0]" time="0.033" /><testcase classname="tests.test_bad_input" name="test_world_from_camera_options_are_checked[extra1---floor must be a finite number]" time="0.038" /><testcase classname="tests.test_bad_input" name="test_world_from_camera_options_are_checked[extra2---pitch-deg must be the camera's angle below the horizon in [-90, 90] degrees, got 95.0; down is positive]" time="0.035" /><testcase classname="tests.test_bad_input" name="test_json_frame_number_cannot_ask_for_gigabytes" time="0.002" /><testcase classname="tests.test_bad_input" name="test_output_equal_to_an_input_is_refused" time="0.165" /><testcase classname="tests.test_bad_input" name="test_unwritable_output_is_refused_before_the_work" time="0.068" /><testcase classname="tests.test_augmenter_rate" name="test_far_rates_are_refused_unless_allowed" time="5.282" /><testcase classname="tests.test_bad_input" name="test_folder_and_missing_file_are_told_apart" time="0.047" /><testcase classname="tests.test_bad_input" name="test_calibration_in_cm_or_mm_gets_the_right_unit_advice[100.0-cm]" time="0.073" /><testcase classname="tests.test_bad_input" name="test_calibration_in_cm_or_mm_gets_the_right_unit_advice[1000.0-mm]" time="0.046" /><testcase classname="tests.test_bad_input" name="test_degenerate_extrinsics_points_are_refused" time="0.364" /><testcase classname="tests.test_bad_input" name="test_triangulation_nothing_passes_writes_nothing" time="16.324" /><testcase classname="tests.test_blazepose" name="test_tracker_on_real_video_against_openpose" time="8.308"><skipped type="pytest.skip" message="BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7f06d21d7d70&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`">/work/main/tests/test_blazepose.py:67: BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7f06d21d7d70&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`</skipped></testcase><testcase classname="tests.test_blazepose" name="test_views_in_parallel_and_decoding_ahead_change_nothing" time="0.000"><skipped type="pytest.skip" message="BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7f06d21d7d70&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`">/work/main/tests/test_blazepose.py:91: BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7f06d21d7d70&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`</skipped></testcase><testcase classname="tests.test_blazepose" name="test_prefetch_order_errors_and_early_stop" time="0.383" /><testcase classname="tests.test_blazepose_models" name="test_installed_files_match_their_hashes_and_load" time="0.000"><skipped type="pytest.skip" message="BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7f06d21d7d70&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`">/work/main/tests/test_blazepose_models.py:25: BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7f06d21d7d70&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`</skipped></testcase><testcase classname="tests.test_blazepose_models" name="test_landmark_model_finds_the_body_openpose_finds" time="0.000"><skipped type="pytest.skip" message="BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7f06d21d7d70&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`">/work/main/tests/test_blazepose_models.py:41: BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7f06d21d7d70&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`</skipped></testcase><testcase classname="tests.test_blazepose_models" name="test_install_from_a_wheel_or_folder_and_refusals" time="0.000"><skipped type="pytest.skip" message="BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7f06d21d7d70&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`">/work/main/tests/test_blazepose_models.py:72: BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7f06d21d7d70&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`</skipped></testcase><testcase classname="tests.test_body_calibration" name="test_calibration_round_trip_recovers_the_model" time="12.329" /><testcase classname="tests.test_augmenter_rate" name="test_fast_input_commits_every_nth_frame_and_peeks_in_between" time="3.053" /><testcase classname="tests.test_body_scaling" name="test_rescale_reproduces_the_trials_marker_distances" time="14.124" /><testcase classname="tests.test_augmenter_rate" name="test_trained_model_adapts_to_its_own_training_rate" time="15.281" /><testcase classname="tests.test_augmenter" name="test_causality" time="0.020" /><testcase classname="tests.test_augmenter" name="test_nan_frame_is_flagged_and_state_held" time="0.021" /><testcase classname="tests.test_augmenter" name="test_windowed_mode_matches_onnxruntime_windows" time="7.092" /><testcase classname="tests.test_body_calibration" name="test_calibrated_model_reproduces_the_static_window_and_its_pose" time="3.880" /><testcase classname="tests.test_augmenter" name="test_cli_reproduces_pose2sim_lstm_trc[pose2sim_demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth-0.0325]" time="0.337" /><testcase classname="tests.test_augmenter" name="test_cli_reproduces_pose2sim_lstm_trc[pose2sim_demo/S00_P00_SingleParticipant/S00_P00_T00_StaticTrial/pose-3d/S00_P00_T00_StaticTrial_0-12_filt_butterworth-0.0293]" time="0.125" /><testcase classname="tests.test_augmenter" name="test_cli_window_mode" time="0.134" /><testcase classname="tests.test_bad_input" name="test_opensim_writes_no_log_next_to_the_model_it_loads" time="0.002"><failure message="ModuleNotFoundError: No module named 'opensim'">tmp_path = PosixPath('/tmp/pytest-of-root/pytest-1/popen-gw3/test_opensim_writes_no_log_nex0')
shared_data = PosixPath('/work/main/.gpu/dataA')

    def test_opensim_writes_no_log_next_to_the_model_it_loads(tmp_path, shared_data):
        """OpenSim changes into a model's folder while loading it and writes ``opensim.log`` there: the
        suite wrote into ``../shared/data``. ``import_opensim`` switches the log file off."""
        import shutil
    
        from conftest import import_opensim, require
    
&gt;       osim = import_opensim()
               ^^^^^^^^^^^^^^^^

tests/test_bad_input.py:388: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    def import_opensim():
        """``opensim`` (a test dependency), with its log file switched off: it would land next to the
        model or data file being read, i.e. in ``../shared/data``."""
&gt;       import opensim as osim
E       ModuleNotFoundError: No module named 'opensim'

tests/conftest.py:112: ModuleNotFoundError</failure></testcase><testcase classname="tests.test_augmenter" name="test_cli_keeps_a_z_up_input_z_up" time="1.786" /><testcase classname="tests.test_bad_input" name="test_synth_never_replaces_files_outside_a_manifest" time="0.032" /><testcase classname="tests.test_bad_input" name="test_synth_out_that_is_a_file_is_an_output_error" time="0.036" /><testcase classname="tests.test_bad_input" name="test_synth_keeps_unlisted_files_and_replaces_only_its_own" time="6.459" /><testcase classname="tests.test_augmenter" name="test_height_in_cm_is_refused" time="0.222" /><testcase classname="tests.test_augmenter" name="test_missing_weights_names_the_install_command" time="0.018" /><testcase classname="tests.test_augmenter" name="test_install_from_dir_converts_the_same_weights" time="0.493" /><testcase classname="tests.test_body_calibration" name="test_angles_from_markers_inverts_fk[template]" time="0.393" /><testcase classname="tests.test_augmenter" name="test_train_on_real_pairs_loss_decreases" time="13.040" /><testcase classname="tests.test_body_calibration" name="test_angles_from_markers_inverts_fk[calibrated]" time="0.430" /><testcase classname="tests.test_consistency" name="test_four_cameras_injected_swaps_repaired_exactly" time="15.193" /><testcase classname="tests.test_body_calibration" name="test_nan_markers_are_handled" time="0.700" /><testcase classname="tests.test_body_scaling" name="test_implausible_factor_is_reported_not_applied" time="2.194" /><testcase classname="tests.test_body_calibration" name="test_calibration_on_the_pose2sim_static_trial" time="3.563" /><testcase classname="tests.test_body_scaling" name="test_pose2sim_static_trial_rescaled_to_the_motion_trial" time="38.951" /><testcase classname="tests.test_bad_input" name="test_outputs_through_links_and_onto_devices" time="0.467" /><testcase classname="tests.test_augmenter_reference" name="test_numpy_reference_matches_onnxruntime" time="0.511" /><testcase classname="tests.test_checkerboard" name="test_extrinsics_from_rendered_board[rvec0]" time="0.100" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[ik-rate_zero]" time="0.021" /><testcase classname="tests.test_checkerboard" name="test_extrinsics_from_rendered_board[rvec1]" time="0.084" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[ik-rate_negative]" time="0.020" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[ik-rate_nan]" time="0.021" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[ik-cut_last_row]" time="0.021" /><testcase classname="tests.test_body_calibration" name="test_calibration_on_the_opencap_walk" time="0.178" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[ik-huge_cell]" time="0.025" /><testcase classname="tests.test_checkerboard" name="test_solve_extrinsics_recovers_qualisys_pose" time="0.807" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[ik-inf_cell]" time="0.022" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[ik-nan_time]" time="0.022" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[ik-time_backwards]" time="0.023" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[ik-duplicate_names]" time="0.021" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[augment-rate_zero]" time="0.389" /><testcase classname="tests.test_body_calibration" name="test_angles_from_markers_batch_shapes_and_gimbal_lock" time="15.468" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[augment-rate_negative]" time="0.065" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[augment-rate_nan]" time="0.065" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[augment-cut_last_row]" time="0.051" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[augment-huge_cell]" time="0.043" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[augment-inf_cell]" time="0.045" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[augment-nan_time]" time="0.048" /><testcase classname="tests.test_checkerboard" name="test_intrinsics_on_real_images_near_qualisys" time="0.001"><skipped type="pytest.skip" message="real data file not found: /work/main/.gpu/dataA/pose2sim_demo/S00_Calibration/intrinsics/int_cam01_img">/work/main/tests/conftest.py:62: real data file not found: /work/main/.gpu/dataA/pose2sim_demo/S00_Calibration/intrinsics/int_cam01_img</skipped></testcase><testcase classname="tests.test_checkerboard" name="test_cli_calibrate_intrinsics_and_extrinsics" time="0.002"><skipped type="pytest.skip" message="real data file not found: /work/main/.gpu/dataA/pose2sim_demo/S00_Calibration/intrinsics/int_cam02_img">/work/main/tests/conftest.py:62: real data file not found: /work/main/.gpu/dataA/pose2sim_demo/S00_Calibration/intrinsics/int_cam02_img</skipped></testcase><testcase classname="tests.test_checkerboard" name="test_cli_extrinsics_from_board_images" time="0.998" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[augment-time_backwards]" time="0.053" /><testcase classname="tests.test_bad_input" name="test_malformed_trc_is_refused[augment-duplicate_names]" time="0.045" /><testcase classname="tests.test_bad_input" name="test_trc_with_trailing_empty_cells_is_still_read" time="0.005" /><testcase classname="tests.test_bad_input" name="test_undetectable_up_axis_gets_the_true_reason[all_nan-&lt;lambda&gt;-every coordinate of the TRC is missing]" time="0.019" /><testcase classname="tests.test_bad_input" name="test_undetectable_up_axis_gets_the_true_reason[upside_down-&lt;lambda&gt;-the TRC is upside down]" time="0.021" /><testcase classname="tests.test_bad_input" name="test_undetectable_up_axis_gets_the_true_reason[feet_missing-&lt;lambda&gt;-foot markers are missing]" time="0.198" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.fk]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.limits]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.model]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.osim]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.plot]" time="0.004" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.rotations]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.scaling]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.segment_frames]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.topology]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.camera]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.camera.checkerboard]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.camera.io]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.camera.model]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.camera.opencv_io]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.camera.world]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.chunks]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.cli]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands._world]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.augment]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.augmenter]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.body]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.calibrate]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.dataset]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.demo]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.evaluate]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.ik]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.live]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.pose]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.robot]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.run]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.synth]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.train]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.triangulate]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.commands.udp]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.consistency]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.consistency.config]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.consistency.stream]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.consistency.swaps]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.conventions]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.config]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.drawing]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.figures]" time="0.011" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.movie]" time="0.008" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.perception]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.report]" time="0.004" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.run]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.demo.session]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.devices]" time="0.005" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.errors]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.ik]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.ik.jacobian]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.ik.joints]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.ik.lm]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.ik.run]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.ik.solve]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.interrupts]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.csv]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.mot]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.npz]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.openpose_json]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.skeleton_concat]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.skeleton_import]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.skeleton_labels]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.skeleton_streams]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.skeleton_text]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.trc]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.io.udp]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.paths]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.derived]" time="0.013" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.fused]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.live]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.offline]" time="0.006" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.outputs]" time="0.007" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.recognition_data]" time="0.005" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.recognize]" time="0.006" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.skeleton_derived]" time="0.003" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.state]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pipeline.viewpoint]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.blazepose]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.blazepose_models]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.estimate]" time="0.003" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.overlay]" time="0.004" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.rtmpose]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.run]" time="0.003" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.sheet]" time="0.003" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.pose.video]" time="0.005" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.precision]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.checkpoint]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.data]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.features]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.losses]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.metrics]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.model]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.train]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.recognition.vote]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.commands]" time="0.007" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.control]" time="0.010"><failure message="ModuleNotFoundError: No module named 'mujoco'">name = 'humar_jax.robot.control'

    @pytest.mark.parametrize("name", [m.name for m in pkgutil.walk_packages(humar_jax.__path__, "humar_jax.")])
    def test_every_module_imports(name):
&gt;       importlib.import_module(name)

tests/test_layout.py:109: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 
/usr/lib/python3.12/importlib/__init__.py:90: in import_module
    return _bootstrap._gcd_import(name[level:], package, level)
           ^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
&lt;frozen importlib._bootstrap&gt;:1387: in _gcd_import
    ???
&lt;frozen importlib._bootstrap&gt;:1360: in _find_and_load
    ???
&lt;frozen importlib._bootstrap&gt;:1331: in _find_and_load_unlocked
    ???
&lt;frozen importlib._bootstrap&gt;:935: in _load_unlocked
    ???
&lt;frozen importlib._bootstrap_external&gt;:995: in exec_module
    ???
&lt;frozen importlib._bootstrap&gt;:488: in _call_with_frames_removed
    ???
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    """The pen controller: force-bounded position control normal to the board, velocity control in it.
    
    Control law (every physics step, joint torques ``tau (7,)`` for the arm's torque motors of
    :mod:`humar_jax.robot.scene`; frames as defined there; ``R = R_world_board``). The controlled point
    is the ``pen_mount`` site (where the tip is with the spring-loaded pen fully out; rigid on the
    flange), its height above the board ``h``; the arm's seven joints are ``q``, the pen's slide is
    passive and not read:
    
    1. **Command -&gt; state**: ``mode' = transitions[mode, command]`` (:mod:`humar_jax.robot.commands`).
    2. **In-plane reference** (velocity control): ``p_ref' = clip(p_ref + speed * dir(mode') * dt,
       workspace)``, ``v_ref = (p_ref' - p_ref) / dt``: the reference moves at ``speed_m_s`` along the
       state's board direction and stops at the workspace rectangle's edges (so does the pen).
    3. **Normal reference** (position control): the height target is ``-press_depth_m`` (behind the
       surface: the pen is pushed into its holder by about that much) with the pen down,
       ``+hover_height_m`` with it up; ``h_ref`` ramps towards it at ``approach_speed_m_s`` (a gentle
       touch-down).
    4. **Tip wrench** (board frame, Cartesian impedance): ``F_xy = kp_plane (p_ref' - p_xy) + kd_plane
       (v_ref - v_xy)``; ``F_n = clip(kp_normal (h_ref - h) + kd_normal (dh_ref - v_n), -press_force_n,
       max_lift_force_n)``. In contact the pen's spring (``k_s``) and this normal servo (``kp_normal``) are
       in series: at rest the pen presses with ``F = pen_preload + k_s c`` (+ the pen's weight), ``c`` the
       spring's compression, ``c = (kp (press_depth - p) - pen_preload) / (k_s + kp)``, ``p`` the tip's
       soft-contact penetration (~0.7 mm); 2.7 N with the defaults (docs/robot.md). The clip bounds what
       the arm can push with, ``press_force_n`` (8 N), even on the holder's end stop. The tilt moment
       ``M = kp_tilt (z_mount x z_des) - kd_tilt w_perp`` keeps the pen axis on the board normal
       (``z_des = -z_board``); its rotation about its own axis is left to the posture term.
    5. **Torques**: ``tau = Jp^T R F + Jr^T M + N (kp_posture (q_nom - q) - kd_posture qdot) + qfrc_bias``
       with ``Jp, Jr (3, 7)`` the mount site's Jacobians (``mj_jacSite``, the arm's columns),
       ``N = I - J^T (J J^T + lam I)^-1 J`` the (damped, static) null-space projector of the 5-D task
       ``J = [Jp; (I - z z^T) Jr]``, ``qfrc_bias`` MuJoCo's gravity + Coriolis torques (arm dofs);
       clipped to the actuators' ``ctrlrange``. ``q_nom`` is the start posture.
    
    Purity / MJX: :func:`controller_step` is a pure function of ``(ControllerConstants, ControllerState,
    command, Observation)``, all arrays, with no MuJoCo call; ``xp`` selects the array module (``numpy``
    for the C MuJoCo loop, ``jax.numpy`` under ``jit``/``vmap``; the constants and state are pytrees).
    The only MuJoCo-specific part is :func:`observe` (C MuJoCo: ``site_xpos``/``site_xmat``,
    ``mj_jacSite``, ``qfrc_bias`` after ``mj_step1``); an MJX port needs the same seven arrays from
    ``mjx.Data`` (``qpos``, ``qvel``, ``qfrc_bias``, ``site_xpos``, ``site_xmat``, and ``mjx``'s ``jac``
    at the mount site), sliced to the arm's dofs.
    """
    
    from __future__ import annotations
    
    import dataclasses
    from typing import NamedTuple
    
    import jax
&gt;   import mujoco
E   ModuleNotFoundError: No module named 'mujoco'

humar_jax/robot/control.py:47: ModuleNotFoundError</failure></testcase><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.decoders]" time="0.013" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.ink]" time="0.002" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.rollouts]" time="0.010"><failure message="ModuleNotFoundError: No module named 'mujoco'">name = 'humar_jax.robot.rollouts'

    @pytest.mark.parametrize("name", [m.name for m in pkgutil.walk_packages(humar_jax.__path__, "humar_jax.")])
    def test_every_module_imports(name):
&gt;       importlib.import_module(name)

tests/test_layout.py:109: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 
/usr/lib/python3.12/importlib/__init__.py:90: in import_module
    return _bootstrap._gcd_import(name[level:], package, level)
           ^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
&lt;frozen importlib._bootstrap&gt;:1387: in _gcd_import
    ???
&lt;frozen importlib._bootstrap&gt;:1360: in _find_and_load
    ???
&lt;frozen importlib._bootstrap&gt;:1331: in _find_and_load_unlocked
    ???
&lt;frozen importlib._bootstrap&gt;:935: in _load_unlocked
    ???
&lt;frozen importlib._bootstrap_external&gt;:995: in exec_module
    ???
&lt;frozen importlib._bootstrap&gt;:488: in _call_with_frames_removed
    ???
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    """Batched simulated drawing trials: per-frame commands ``(W, F)`` -&gt; controller -&gt; physics, on two
    backends with one API, and the drawing metrics (square closure, corners).
    
    The label side (protocol, injected recognition errors, decoders, command latency and spurious
    commands) is :mod:`humar_jax.robot.trials`; its ``(W, F)`` commands (10 Hz) drive :func:`rollout`:
    frame ``f``'s command is applied at the first physics step of the frame (``NONE`` on the others;
    the transitions are idempotent, so this equals holding it). Every physics step runs the closed-loop
    control law of :mod:`humar_jax.robot.control` on that step's state, as :func:`control.simulate` does:
    position stage (kinematics, contacts, Jacobian, bias forces), control, then the rest of the step.
    
    Backends (``backend=``):
    
    * ``"mjx"``: ``mujoco.mjx`` under ``jit(vmap(scan))`` over worlds (float32). One step is
      ``fwd_position`` + ``fwd_velocity`` -&gt; :func:`control.controller_step` (``jax.numpy``) -&gt;
      ``fwd_actuation`` + ``fwd_acceleration`` + the constraint solver + ``implicit`` (implicitfast),
      i.e. ``mjx.step`` split where C MuJoCo splits ``mj_step1`` / ``mj_step2``.
    * ``"c"``: C MuJoCo (float64), one ``MjData`` per world, ``mj_step1`` -&gt; the same control law,
      ``jit(vmap)``-ed over the worlds, once per step for all worlds -&gt; ``mj_step2``. Why not
      ``mujoco.rollout``: it integrates open-loop control sequences; this controller needs the state's
      Jacobian and bias forces at every 2 ms step (its 4000 N/m plane servo and 80 N s/m normal
      damping), and holding the torques over a chunk of steps would change the closed loop (and its
      agreement with MJX). So the C backend pays a Python call per world and step (``mj_step1``,
      ``mj_jacSite``, copies, ``mj_step2``) plus one batched controller call per step; worlds are split
      over ``threads`` threads (MuJoCo's calls release the GIL).
    
    Both record every ``record_every_steps`` steps: the tip (board frame), the mode, whether the board
    was wiped in the interval; the contact is geometric (:func:`humar_jax.robot.ink.contact_from_height`)
    on both, so their ink compares like for like. ``tests/test_robot_rollouts.py`` checks they agree.
    """
    
    from __future__ import annotations
    
    import dataclasses
    import functools
    import os
    from concurrent.futures import ThreadPoolExecutor
    
    import jax
    import jax.numpy as jnp
&gt;   import mujoco
E   ModuleNotFoundError: No module named 'mujoco'

humar_jax/robot/rollouts.py:40: ModuleNotFoundError</failure></testcase><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.scene]" time="0.006"><failure message="ModuleNotFoundError: No module named 'mujoco'">name = 'humar_jax.robot.scene'

    @pytest.mark.parametrize("name", [m.name for m in pkgutil.walk_packages(humar_jax.__path__, "humar_jax.")])
    def test_every_module_imports(name):
&gt;       importlib.import_module(name)

tests/test_layout.py:109: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 
/usr/lib/python3.12/importlib/__init__.py:90: in import_module
    return _bootstrap._gcd_import(name[level:], package, level)
           ^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
&lt;frozen importlib._bootstrap&gt;:1387: in _gcd_import
    ???
&lt;frozen importlib._bootstrap&gt;:1360: in _find_and_load
    ???
&lt;frozen importlib._bootstrap&gt;:1331: in _find_and_load_unlocked
    ???
&lt;frozen importlib._bootstrap&gt;:935: in _load_unlocked
    ???
&lt;frozen importlib._bootstrap_external&gt;:995: in exec_module
    ???
&lt;frozen importlib._bootstrap&gt;:488: in _call_with_frames_removed
    ???
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    """The drawing scene: a KUKA LBR iiwa 14 with a pen on its flange, a whiteboard, a floor, a light.
    
    Two models load here, both as C MuJoCo ``mujoco.MjModel``:
    
    * :func:`load_model` -- the package's own model, ``assets/iiwa14_pen.xml``: primitive geometry
      (capsules, cylinders, boxes; no meshes, so it needs no data file) with Menagerie's kinematics and
      inertias copied from its MJCF text (Menagerie ``kuka_iiwa_14``, BSD-3-Clause, derived from Drake's
      URDF; see the XML's header). The board pose and size and the pen's length come from a
      :class:`SceneConfig` (applied through ``mujoco.MjSpec`` before compiling).
    * :func:`load_menagerie_model` -- Menagerie's own ``scene.xml`` from the shared data, the
      independent reference ``tests/test_robot_scene.py`` compares the forward kinematics against.
    
    Frames (used throughout ``humar_jax.robot``):
    
    * ``world``: MuJoCo's world, z up, the robot base at the origin.
    * ``board``: origin at the centre of the writing surface; ``z`` is the surface's outward normal
      (towards the pen); ``x`` is "right" and ``y`` is "forward" for the commands
      (:mod:`humar_jax.robot.commands`). By default the board lies horizontally in front of the robot,
      so, seen from the robot looking along +x_world, right = -y_world and forward = +x_world (away
      from the base). ``R_world_board`` maps board coordinates to world ones.
    * ``tip``: the ``pen_tip`` site, at the pen's far end on its axis; its z axis is the pen axis
      pointing out of the flange. ``mount``: the ``pen_mount`` site, rigid on the flange, where the tip
      is when the pen is fully out; the controller positions it (the pen slides, see below).
    
    The pen sits in a spring-loaded holder (a slide joint ``pen_slide`` along the pen axis, ``q`` = how
    far the pen is pushed in, ``0..pen_travel_m``; spring ``pen_spring_n_m`` with ``pen_preload_n`` at
    ``q = 0``, viscous damping ``pen_damping_n_s_m``), as pen plotters and drawing robots hold a pen. It
    is there for a reason found in simulation: with the pen rigid on the flange, the tip's friction on
    the board (through the arm's inertia coupling of lateral and normal motion) made it hop at ~50 Hz
    while sliding (in contact 40 % of the steps, 10 N peaks), whatever the controller's normal damping
    or MuJoCo's contact parameters; the light sprung pen stays on the board, provided the friction
    cones are elliptic (``option cone="elliptic"``): with pyramidal ones it still bounced (in contact
    98 % of the steps, ink broken into ~90 strokes over a square).
    
    Only the pen-tip sphere (geom ``pen_tip``) and the board (geom ``board``) collide; the arm's
    geometry is visual (no self- or floor-collision is modelled). Actuators are joint torque motors
    (Menagerie's torque limits as ``ctrlrange``): the controller (:mod:`humar_jax.robot.control`)
    computes torques, so the force the pen presses with is set directly and bounded by clipping,
    rather than emerging from a position servo's stiffness. Joint damping (2 N m s/rad) and armature
    (0.01 kg m^2) are added (not in Menagerie; the real arm's gears have both): the damping is
    integrated implicitly by ``implicitfast`` and keeps the light wrist stable at a 2 ms step.
    """
    
    from __future__ import annotations
    
    import dataclasses
    from pathlib import Path
    
&gt;   import mujoco
E   ModuleNotFoundError: No module named 'mujoco'

humar_jax/robot/scene.py:49: ModuleNotFoundError</failure></testcase><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.server]" time="0.012"><failure message="ModuleNotFoundError: No module named 'mujoco'">name = 'humar_jax.robot.server'

    @pytest.mark.parametrize("name", [m.name for m in pkgutil.walk_packages(humar_jax.__path__, "humar_jax.")])
    def test_every_module_imports(name):
&gt;       importlib.import_module(name)

tests/test_layout.py:109: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 
/usr/lib/python3.12/importlib/__init__.py:90: in import_module
    return _bootstrap._gcd_import(name[level:], package, level)
           ^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
&lt;frozen importlib._bootstrap&gt;:1387: in _gcd_import
    ???
&lt;frozen importlib._bootstrap&gt;:1360: in _find_and_load
    ???
&lt;frozen importlib._bootstrap&gt;:1331: in _find_and_load_unlocked
    ???
&lt;frozen importlib._bootstrap&gt;:935: in _load_unlocked
    ???
&lt;frozen importlib._bootstrap_external&gt;:995: in exec_module
    ???
&lt;frozen importlib._bootstrap&gt;:488: in _call_with_frames_removed
    ???
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    """The robot process: the recogniser's UDP datagrams -&gt; a decoder -&gt; commands -&gt; the KUKA pen
    simulation in C MuJoCo, paced by the wall clock (``humar robot``; docs/robot.md, "The robot process").
    
    One loop, every ``loop_period_s`` (20 ms):
    
    1. **Physics to the wall clock.** The simulation runs the 2 ms steps of :mod:`humar_jax.robot.control`
       (``mj_step1``, the control law, ``mj_step2``, as :func:`control.simulate`) until its time reaches
       the wall clock. A command is applied at the step of the wall time its datagram was *received* (so
       the loop period adds no latency and no jitter; only the 2 ms step quantises it). When the physics
       cannot keep up by more than ``max_lag_s``, the simulation slips behind the wall clock (counted).
    2. **Datagrams until the next period.** :class:`~humar_jax.io.udp.ActionReceiver` drops and counts
       garbage, truncated, corrupted and replayed (duplicate, late) datagrams. An accepted one whose
       flags say the recogniser has no recognition yet (``ignore_flags``), or whose probabilities are
       absent (all zero), keeps the link alive but is not decoded; one that lacks a label group the
       command map needs (or has another class count) is *unusable*: counted, and it does not keep the
       link alive. The others feed each needed group's probabilities to its decoder
       (:mod:`humar_jax.robot.decoders`, the same ``step`` as the offline trials); a *new* confirmation of
       a mapped label emits its command once (the lower group's wins when both emit on one datagram, as
       :func:`humar_jax.robot.trials.decode_commands`).
    3. **A silent sender.** No usable datagram for ``hold_s``: the robot holds its state (logged); for
       ``pause_s``: it goes to ``PAUSE`` (pen stays where it is, motion stops; in ``INIT`` nothing
       changes), at exactly ``last datagram + pause_s``. When datagrams return, the state from before the
       pause is restored (the decoder's confirmed label did not change meanwhile, so no command would
       restore it). A new session id (a restarted sender) is accepted and logged; the decoders keep their
       state (a re-confirmation of the same label after a restart would repeat its command: a second
       PEN_UP would wipe the board).
    
    Everything that happens is an :class:`Event` (``confirm``, ``command``, ``state``, ``link``,
    ``session``, ``ink``); :func:`write_outputs` writes the log (CSV), the ink trace (JSON or CSV, board metres) and a
    PNG of the board, all staged (:func:`humar_jax.safe_io.staged`: all or none).
    """
    
    from __future__ import annotations
    
    import collections
    import dataclasses
    import time
    from pathlib import Path
    from typing import Callable, NamedTuple
    
    import jax
&gt;   import mujoco
E   ModuleNotFoundError: No module named 'mujoco'

humar_jax/robot/server.py:42: ModuleNotFoundError</failure></testcase><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.robot.trials]" time="0.011" /><testcase classname="tests.test_chunks" name="test_scan_chunks_matches_numpy_with_few_shapes" time="0.994" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.safe_io]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.skeletons]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.actions]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.files]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.genbody]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.gestures]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.motions]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.noise]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.render]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.rigs]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.sessions]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.splits]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.trajectory]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.synth.viewpoint]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.triangulation]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.validate]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.wheels]" time="0.173" /><testcase classname="tests.test_chunks" name="test_augment_sequence_compiles_a_few_times_for_17_lengths[60.0]" time="10.064" /><testcase classname="tests.test_augmenter" name="test_missing_input_keypoints_are_named" time="0.002" /><testcase classname="tests.test_augmenter" name="test_install_from_a_folder_without_weights_is_refused" time="0.019" /><testcase classname="tests.test_augmenter" name="test_cli_refuses_wrong_units_up_axis_and_window" time="0.117" /><testcase classname="tests.test_augmenter" name="test_keypoint_scale_check_against_height" time="0.002" /><testcase classname="tests.test_augmenter" name="test_interrupted_install_leaves_the_old_install_whole" time="0.117" /><testcase classname="tests.test_augmenter" name="test_checkpoint_is_written_whole_or_not_at_all" time="4.061" /><testcase classname="tests.test_consistency" name="test_repair_off_equals_plain_triangulation" time="0.029" /><testcase classname="tests.test_consistency" name="test_two_cameras_whole_body_mirror_repaired_from_history" time="14.883" /><testcase classname="tests.test_live" name="test_live_loop_survives_faults_with_the_right_flags_and_bounded_latency" time="81.763" /><testcase classname="tests.test_augmenter" name="test_train_cli_checks_every_output_before_work" time="0.626" /><testcase classname="tests.test_chunks" name="test_augment_sequence_compiles_a_few_times_for_17_lengths[10.0]" time="12.577" /><testcase classname="tests.test_augmenter_rate" name="test_plan_substeps_brings_the_lstm_near_60_hz" time="0.001" /><testcase classname="tests.test_augmenter_rate" name="test_60_hz_runs_one_lstm_step_per_frame" time="3.359" /><testcase classname="tests.test_body_calibration" name="test_median_window_ignores_an_ankle_thrown_away_in_30_percent_of_the_frames" time="1.546" /><testcase classname="tests.test_augmenter_rate" name="test_docs_rate_table_is_what_plan_rate_does" time="0.002" /><testcase classname="tests.test_augmenter_rate" name="test_substeps_equal_the_plain_step_on_interpolated_frames[10.0-6]" time="4.436" /><testcase classname="tests.test_body_calibration" name="test_implausible_geometry_is_refused_naming_the_segment_and_the_cause" time="0.612" /><testcase classname="tests.test_body_calibration" name="test_plausibility_bounds_pass_every_real_subject" time="5.228" /><testcase classname="tests.test_augmenter_rate" name="test_substeps_equal_the_plain_step_on_interpolated_frames[25.0-2]" time="2.899" /><testcase classname="tests.test_body_fk" name="test_fk_matches_numpy_reference_float64" time="1.850" /><testcase classname="tests.test_ik" name="test_cli_bad_trc" time="0.051" /><testcase classname="tests.test_body_fk" name="test_anatomical_signs_closed_form" time="2.524" /><testcase classname="tests.test_consistency" name="test_two_cameras_mirror_from_the_first_frame_resolved_by_chirality" time="29.791" /><testcase classname="tests.test_chunks" name="test_augment_windowed_compiles_a_few_times_for_17_lengths" time="43.177" /><testcase classname="tests.test_ik" name="test_cli_bad_units_truncation_and_windows" time="9.204" /><testcase classname="tests.test_body_fk" name="test_root_is_opensim_pelvis" time="0.490" /><testcase classname="tests.test_body_fk" name="test_fk_gradients_match_central_differences" time="27.199" /><testcase classname="tests.test_ik" name="test_arm_reseed_leaves_wrong_arm_basins" time="19.146" /><testcase classname="tests.test_calib_io" name="test_pose2sim_toml_matches_file" time="1.270" /><testcase classname="tests.test_calib_io" name="test_qca_equals_pose2sim_toml" time="0.023" /><testcase classname="tests.test_calib_io" name="test_pose2sim_triangulation_reproduced_with_our_cameras" time="1.235" /><testcase classname="tests.test_calib_io" name="test_toml_round_trip" time="1.943" /><testcase classname="tests.test_calib_io" name="test_opencv_stereo_pair_from_stereocalibrate[None]" time="2.463" /><testcase classname="tests.test_calib_io" name="test_opencv_stereo_pair_from_stereocalibrate[mm]" time="0.209" /><testcase classname="tests.test_calib_io" name="test_opencv_per_camera_layouts" time="0.804" /><testcase classname="tests.test_calib_io" name="test_panoptic_projection_matches_cv2" time="2.599" /><testcase classname="tests.test_calib_io" name="test_millimetres_refused_and_converted" time="0.107" /><testcase classname="tests.test_calib_io" name="test_non_rotation_refused" time="0.220" /><testcase classname="tests.test_calib_io" name="test_bad_files_named_in_errors" time="0.242" /><testcase classname="tests.test_cameras" name="test_project_matches_cv2[True]" time="1.698" /><testcase classname="tests.test_cameras" name="test_project_matches_cv2[False]" time="1.293" /><testcase classname="tests.test_cameras" name="test_project_grad_matches_finite_differences" time="3.430" /><testcase classname="tests.test_ik_real" name="test_root_convention_matches_opensim" time="0.002"><failure message="ModuleNotFoundError: No module named 'opensim'">shared_data = PosixPath('/work/main/.gpu/dataA')

    def test_root_convention_matches_opensim(shared_data):
&gt;       osim = import_opensim()
               ^^^^^^^^^^^^^^^^

tests/test_ik_real.py:76: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    def import_opensim():
        """``opensim`` (a test dependency), with its log file switched off: it would land next to the
        model or data file being read, i.e. in ``../shared/data``."""
&gt;       import opensim as osim
E       ModuleNotFoundError: No module named 'opensim'

tests/conftest.py:112: ModuleNotFoundError</failure></testcase><testcase classname="tests.test_cameras" name="test_undistort_matches_cv2" time="2.118" /><testcase classname="tests.test_body_fk" name="test_fk_float32_vmap_and_no_recompile" time="1.127" /><testcase classname="tests.test_consistency" name="test_jump_gate_rejects_and_reacquires" time="12.642" /><testcase classname="tests.test_body_fk" name="test_mirrored_motion_gives_mirrored_markers" time="4.052" /><testcase classname="tests.test_cameras" name="test_undistort_inverts_projection_with_skew" time="9.029" /><testcase classname="tests.test_body_fk" name="test_joint_limit_table" time="0.006" /><testcase classname="tests.test_body_fk" name="test_body_plot_cli" time="8.623" /><testcase classname="tests.test_cameras" name="test_rodrigues_matches_cv2_and_is_nan_safe" time="2.259" /><testcase classname="tests.test_consistency" name="test_bone_gate_rejects_the_end_that_moved" time="11.673" /><testcase classname="tests.test_cameras" name="test_default_stereo_rig_geometry" time="1.244" /><testcase classname="tests.test_chunks" name="test_training_validation_compiles_a_few_times_for_17_lengths" time="15.390" /><testcase classname="tests.test_body_frames_opensim" name="test_analytic_angles_follow_opensim_on_the_opencap_walk" time="9.869" /><testcase classname="tests.test_cameras" name="test_look_at_and_stack" time="0.926" /><testcase classname="tests.test_cameras" name="test_validate_rig_refuses_bad_cameras" time="0.023" /><testcase classname="tests.test_cameras" name="test_subset_by_name_or_index_and_its_errors" time="0.965" /><testcase classname="tests.test_checkerboard" name="test_board_object_points" time="0.002" /><testcase classname="tests.test_checkerboard" name="test_corners_on_rendered_board[0]" time="0.641" /><testcase classname="tests.test_checkerboard" name="test_corners_on_rendered_board[640]" time="0.773" /><testcase classname="tests.test_recognition_metrics" name="test_frame_metrics_refuse_bad_input[args3-integer]" time="0.001" /><testcase classname="tests.test_recognition_metrics" name="test_frame_metrics_refuse_bad_input[args4-NaN]" time="0.001" /><testcase classname="tests.test_recognition_metrics" name="test_frame_metrics_refuse_bad_input[args5-no frames]" time="0.001" /><testcase classname="tests.test_recognition_metrics" name="test_frame_metrics_refuse_bad_input[args6-\\(N, C\\)]" time="0.001" /><testcase classname="tests.test_recognition_metrics" name="test_grouped_metrics_average_the_groups" time="0.007" /><testcase classname="tests.test_recognition_metrics" name="test_category_f1_means_present_classes" time="0.001" /><testcase classname="tests.test_recognition_metrics" name="test_segments" time="0.007" /><testcase classname="tests.test_recognition_metrics" name="test_levenshtein_equals_exhaustive_alignment" time="0.052" /><testcase classname="tests.test_recognition_metrics" name="test_difflib_is_not_a_levenshtein_reference" time="0.001" /><testcase classname="tests.test_recognition_metrics" name="test_edit_score_hand_worked" time="0.001" /><testcase classname="tests.test_recognition_metrics" name="test_edit_score_random_against_brute_force_and_symmetric" time="0.019" /><testcase classname="tests.test_recognition_metrics" name="test_f1_shifted_boundaries_hand_worked" time="0.002" /><testcase classname="tests.test_recognition_metrics" name="test_f1_over_segmentation_hand_worked" time="0.001" /><testcase classname="tests.test_recognition_metrics" name="test_f1_greedy_matching_is_not_symmetric_below_one_half" time="0.001" /><testcase classname="tests.test_recognition_metrics" name="test_f1_degenerate_cases" time="0.002" /><testcase classname="tests.test_recognition_metrics" name="test_f1_random_against_reference_and_symmetric_above_one_half" time="0.776" /><testcase classname="tests.test_recognition_metrics" name="test_segment_metrics_pool_like_ms_tcn" time="0.001" /><testcase classname="tests.test_recognition_metrics" name="test_long_sequences" time="0.716" /><testcase classname="tests.test_recognition_metrics" name="test_confusion_matches_sklearn" time="0.022" /><testcase classname="tests.test_recognition_metrics" name="test_plot_confusion_writes_an_image[17]" time="3.982" /><testcase classname="tests.test_recognition_metrics" name="test_plot_confusion_writes_an_image[7]" time="1.086" /><testcase classname="tests.test_pose_cli" name="test_pose_refusals_write_nothing" time="0.331" /><testcase classname="tests.test_recognition_default" name="test_default_checkpoint_loads" time="0.005" /><testcase classname="tests.test_recognition_default" name="test_default_checkpoint_on_fresh_subjects" time="110.461" /><testcase classname="tests.test_recognition_metrics" name="test_plot_confusion_writes_an_image[10]" time="1.486" /><testcase classname="tests.test_consistency" name="test_causal_and_resumable" time="10.923" /><testcase classname="tests.test_recognition_metrics" name="test_plot_confusion_refuses" time="0.037" /><testcase classname="tests.test_recognition_metrics" name="test_module_imports_neither_sklearn_nor_matplotlib_nor_jax" time="0.772" /><testcase classname="tests.test_recognition_model" name="test_tmse_equals_numpy_float64" time="1.960" /><testcase classname="tests.test_ik_real" name="test_opencap_walk_vs_opensim" time="30.580" /><testcase classname="tests.test_ik_real" name="test_opencap_walk_auto_calibration" time="17.246" /><testcase classname="tests.test_recognition_model" name="test_tmse_gradient_current_step_only" time="1.174" /><testcase classname="tests.test_live" name="test_humar_live_sends_labels_a_receiver_accepts_among_garbage" time="33.770" /><testcase classname="tests.test_chunks" name="test_run_ik_compiles_once_for_several_lengths" time="36.459" /><testcase classname="tests.test_recognition_model" name="test_per_step_ce_equals_numpy_with_class_weights_and_padding" time="4.956" /><testcase classname="tests.test_consistency" name="test_bad_frames_do_not_poison_the_state" time="0.081" /><testcase classname="tests.test_consistency" name="test_config_errors" time="0.001" /><testcase classname="tests.test_consistency" name="test_cli_repairs_a_mirrored_camera" time="1.165" /><testcase classname="tests.test_ik_real" name="test_pose2sim_demo_vs_opensim" time="2.919" /><testcase classname="tests.test_recognition_model" name="test_shapes[act]" time="43.757" /><testcase classname="tests.test_mot" name="test_write_read_round_trip" time="0.010" /><testcase classname="tests.test_mot" name="test_opensim_reads_our_file" time="0.002"><failure message="ModuleNotFoundError: No module named 'opensim'">tmp_path = PosixPath('/tmp/pytest-of-root/pytest-1/popen-gw0/test_opensim_reads_our_file0')

    def test_opensim_reads_our_file(tmp_path):
&gt;       osim = import_opensim()
               ^^^^^^^^^^^^^^^^

tests/test_mot.py:40: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    def import_opensim():
        """``opensim`` (a test dependency), with its log file switched off: it would land next to the
        model or data file being read, i.e. in ``../shared/data``."""
&gt;       import opensim as osim
E       ModuleNotFoundError: No module named 'opensim'

tests/conftest.py:112: ModuleNotFoundError</failure></testcase><testcase classname="tests.test_mot" name="test_reads_opensim_files" time="0.003"><failure message="ModuleNotFoundError: No module named 'opensim'">shared_data = PosixPath('/work/main/.gpu/dataA')

    def test_reads_opensim_files(shared_data):
        walk = require(shared_data / "opencap_walk" / "walk.mot")
        columns, data, in_degrees = read_mot(walk)
        assert in_degrees and data.shape == (222, 42)
        assert columns[:7] == ("time", "pelvis_tilt", "pelvis_list", "pelvis_rotation",
                               "pelvis_tx", "pelvis_ty", "pelvis_tz")
        # independent reference: the same file through OpenSim's own parser
&gt;       osim = import_opensim()
               ^^^^^^^^^^^^^^^^

tests/test_mot.py:60: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    def import_opensim():
        """``opensim`` (a test dependency), with its log file switched off: it would land next to the
        model or data file being read, i.e. in ``../shared/data``."""
&gt;       import opensim as osim
E       ModuleNotFoundError: No module named 'opensim'

tests/conftest.py:112: ModuleNotFoundError</failure></testcase><testcase classname="tests.test_mot" name="test_bad_files" time="0.143" /><testcase classname="tests.test_osim_export" name="test_opensim_loads_the_exported_model" time="0.001"><error message="failed on setup with &quot;ModuleNotFoundError: No module named 'opensim'&quot;">@pytest.fixture(scope="module")
    def osim():
&gt;       osim = import_opensim()  # no opensim.log next to the inputs or in the repository
               ^^^^^^^^^^^^^^^^

tests/test_osim_export.py:44: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    def import_opensim():
        """``opensim`` (a test dependency), with its log file switched off: it would land next to the
        model or data file being read, i.e. in ``../shared/data``."""
&gt;       import opensim as osim
E       ModuleNotFoundError: No module named 'opensim'

tests/conftest.py:112: ModuleNotFoundError</error></testcase><testcase classname="tests.test_osim_export" name="test_opensim_markers_equal_our_fk[template]" time="0.000"><error message="failed on setup with &quot;ModuleNotFoundError: No module named 'opensim'&quot;">@pytest.fixture(scope="module")
    def osim():
&gt;       osim = import_opensim()  # no opensim.log next to the inputs or in the repository
               ^^^^^^^^^^^^^^^^

tests/test_osim_export.py:44: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    def import_opensim():
        """``opensim`` (a test dependency), with its log file switched off: it would land next to the
        model or data file being read, i.e. in ``../shared/data``."""
&gt;       import opensim as osim
E       ModuleNotFoundError: No module named 'opensim'

tests/conftest.py:112: ModuleNotFoundError</error></testcase><testcase classname="tests.test_osim_export" name="test_opensim_markers_equal_our_fk[static_constants]" time="0.000"><error message="failed on setup with &quot;ModuleNotFoundError: No module named 'opensim'&quot;">@pytest.fixture(scope="module")
    def osim():
&gt;       osim = import_opensim()  # no opensim.log next to the inputs or in the repository
               ^^^^^^^^^^^^^^^^

tests/test_osim_export.py:44: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    def import_opensim():
        """``opensim`` (a test dependency), with its log file switched off: it would land next to the
        model or data file being read, i.e. in ``../shared/data``."""
&gt;       import opensim as osim
E       ModuleNotFoundError: No module named 'opensim'

tests/conftest.py:112: ModuleNotFoundError</error></testcase><testcase classname="tests.test_osim_export" name="test_flexion_is_positive_in_opensim" time="0.000"><error message="failed on setup with &quot;ModuleNotFoundError: No module named 'opensim'&quot;">@pytest.fixture(scope="module")
    def osim():
&gt;       osim = import_opensim()  # no opensim.log next to the inputs or in the repository
               ^^^^^^^^^^^^^^^^

tests/test_osim_export.py:44: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    def import_opensim():
        """``opensim`` (a test dependency), with its log file switched off: it would land next to the
        model or data file being read, i.e. in ``../shared/data``."""
&gt;       import opensim as osim
E       ModuleNotFoundError: No module named 'opensim'

tests/conftest.py:112: ModuleNotFoundError</error></testcase><testcase classname="tests.test_osim_export" name="test_our_mot_plays_in_opensim" time="0.000"><error message="failed on setup with &quot;ModuleNotFoundError: No module named 'opensim'&quot;">@pytest.fixture(scope="module")
    def osim():
&gt;       osim = import_opensim()  # no opensim.log next to the inputs or in the repository
               ^^^^^^^^^^^^^^^^

tests/test_osim_export.py:44: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    def import_opensim():
        """``opensim`` (a test dependency), with its log file switched off: it would land next to the
        model or data file being read, i.e. in ``../shared/data``."""
&gt;       import opensim as osim
E       ModuleNotFoundError: No module named 'opensim'

tests/conftest.py:112: ModuleNotFoundError</error></testcase><testcase classname="tests.test_osim_export" name="test_opensim_ik_on_the_exported_model" time="0.001"><error message="failed on setup with &quot;ModuleNotFoundError: No module named 'opensim'&quot;">@pytest.fixture(scope="module")
    def osim():
&gt;       osim = import_opensim()  # no opensim.log next to the inputs or in the repository
               ^^^^^^^^^^^^^^^^

tests/test_osim_export.py:44: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    def import_opensim():
        """``opensim`` (a test dependency), with its log file switched off: it would land next to the
        model or data file being read, i.e. in ``../shared/data``."""
&gt;       import opensim as osim
E       ModuleNotFoundError: No module named 'opensim'

tests/conftest.py:112: ModuleNotFoundError</error></testcase><testcase classname="tests.test_osim_export" name="test_cli_writes_the_model_and_refuses_to_overwrite_inputs" time="0.145"><error message="failed on setup with &quot;ModuleNotFoundError: No module named 'opensim'&quot;">@pytest.fixture(scope="module")
    def osim():
&gt;       osim = import_opensim()  # no opensim.log next to the inputs or in the repository
               ^^^^^^^^^^^^^^^^

tests/test_osim_export.py:44: 
_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ 

    def import_opensim():
        """``opensim`` (a test dependency), with its log file switched off: it would land next to the
        model or data file being read, i.e. in ``../shared/data``."""
&gt;       import opensim as osim
E       ModuleNotFoundError: No module named 'opensim'

tests/conftest.py:112: ModuleNotFoundError</error></testcase><testcase classname="tests.test_cli" name="test_help_lists_every_subcommand" time="0.026" /><testcase classname="tests.test_cli" name="test_subcommand_help[demo]" time="0.017" /><testcase classname="tests.test_cli" name="test_subcommand_help[calibrate]" time="0.016" /><testcase classname="tests.test_cli" name="test_subcommand_help[triangulate]" time="0.019" /><testcase classname="tests.test_cli" name="test_subcommand_help[body]" time="0.019" /><testcase classname="tests.test_cli" name="test_subcommand_help[ik]" time="0.017" /><testcase classname="tests.test_cli" name="test_subcommand_help[augment]" time="0.017" /><testcase classname="tests.test_cli" name="test_subcommand_help[augmenter]" time="0.016" /><testcase classname="tests.test_cli" name="test_subcommand_help[synth]" time="0.020" /><testcase classname="tests.test_cli" name="test_subcommand_help[dataset]" time="0.017" /><testcase classname="tests.test_cli" name="test_subcommand_help[train]" time="0.200" /><testcase classname="tests.test_pose_cli" name="test_pose_on_real_videos_writes_openpose_json_close_to_openpose" time="8.456"><skipped type="pytest.skip" message="BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7fed288181a0&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`">/work/main/tests/test_pose_cli.py:27: BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7fed288181a0&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`</skipped></testcase><testcase classname="tests.test_pose_cli" name="test_frames_are_paired_by_timestamp" time="0.099" /><testcase classname="tests.test_pose_cli" name="test_rtmpose_backend_plumbing" time="0.167"><skipped type="pytest.skip" message="BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7fed288181a0&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`">/work/main/tests/test_pose_cli.py:75: BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7fed288181a0&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`</skipped></testcase><testcase classname="tests.test_recognition_model" name="test_config_errors[changes1-divisible]" time="0.002" /><testcase classname="tests.test_recognition_model" name="test_config_errors[changes2-at least 2]" time="0.001" /><testcase classname="tests.test_recognition_model" name="test_config_errors[changes3-num_classes]" time="0.001" /><testcase classname="tests.test_recognition_model" name="test_config_errors[changes4-dropout]" time="0.001" /><testcase classname="tests.test_recognition_model" name="test_config_errors[changes5-tmse_tau]" time="0.001" /><testcase classname="tests.test_recognition_model" name="test_config_errors[changes6-tmse_lambda]" time="0.001" /><testcase classname="tests.test_recognition_model" name="test_config_errors[changes7-num_layers]" time="0.001" /><testcase classname="tests.test_recognition_model" name="test_config_errors[changes8-head_activation]" time="0.001" /><testcase classname="tests.test_recognition_model" name="test_config_properties_and_input_shape_check" time="0.714" /><testcase classname="tests.test_recognition_train" name="test_deterministic_and_resumable_through_the_checkpoint" time="63.487" /><testcase classname="tests.test_recognition_model" name="test_shapes[act-loss]" time="11.233"><failure message="AssertionError: &#10;Arrays are not equal&#10;&#10;Mismatched elements: 7 / 21 (33.3%)&#10;First 5 mismatches are at indices:&#10; [2, 0]: 0.4979073107242584 (ACTUAL), 0.49781543016433716 (DESIRED)&#10; [2, 1]: 0.6050306558609009 (ACTUAL), 0.6050639152526855 (DESIRED)&#10; [2, 2]: -0.28077977895736694 (ACTUAL), -0.2809355854988098 (DESIRED)&#10; [2, 3]: 0.8007990717887878 (ACTUAL), 0.8008455634117126 (DESIRED)&#10; [2, 4]: -0.21279406547546387 (ACTUAL), -0.21290044486522675 (DESIRED)&#10;Max absolute difference among violations: 0.00023752&#10;Max relative difference among violations: 0.00285825&#10; ACTUAL: array([[-0.939104,  0.77065 ,  0.0237  , -0.346532,  0.497259,  0.449678,&#10;        -0.490151],&#10;       [-0.018059,  0.725771, -0.327503, -0.129559, -0.014933,  0.108732,...&#10; DESIRED: array([[-0.939104,  0.77065 ,  0.0237  , -0.346532,  0.497259,  0.449678,&#10;        -0.490151],&#10;       [-0.018059,  0.725771, -0.327503, -0.129559, -0.014933,  0.108732,...">models = {'act': (ModelConfig(variant='act', window=20, num_inputs=12, num_classes=7, d_model=64, num_heads=1, num_layers=4, ml..., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.], dtype=float32)}, ...}, ...})}
variant = 'act-loss'

    @pytest.mark.parametrize("variant", VARIANTS)
    def test_shapes(models, variant):
        cfg, params = models[variant]
        x = jax.random.normal(jax.random.key(3), (B, cfg.window, F))
        logits = _apply(cfg, params, x)
        assert logits.shape == ((B, cfg.window, C) if cfg.per_step else (B, C))
        last = window_logits(params, cfg, x)
        assert last.shape == (B, C)
&gt;       np.testing.assert_array_equal(np.asarray(last), np.asarray(logits if variant == "act" else logits[:, -1]))
E       AssertionError: 
E       Arrays are not equal
E       
E       Mismatched elements: 7 / 21 (33.3%)
E       First 5 mismatches are at indices:
E        [2, 0]: 0.4979073107242584 (ACTUAL), 0.49781543016433716 (DESIRED)
E        [2, 1]: 0.6050306558609009 (ACTUAL), 0.6050639152526855 (DESIRED)
E        [2, 2]: -0.28077977895736694 (ACTUAL), -0.2809355854988098 (DESIRED)
E        [2, 3]: 0.8007990717887878 (ACTUAL), 0.8008455634117126 (DESIRED)
E        [2, 4]: -0.21279406547546387 (ACTUAL), -0.21290044486522675 (DESIRED)
E       Max absolute difference among violations: 0.00023752
E       Max relative difference among violations: 0.00285825
E        ACTUAL: array([[-0.939104,  0.77065 ,  0.0237  , -0.346532,  0.497259,  0.449678,
E               -0.490151],
E              [-0.018059,  0.725771, -0.327503, -0.129559, -0.014933,  0.108732,...
E        DESIRED: array([[-0.939104,  0.77065 ,  0.0237  , -0.346532,  0.497259,  0.449678,
E               -0.490151],
E              [-0.018059,  0.725771, -0.327503, -0.129559, -0.014933,  0.108732,...

tests/test_recognition_model.py:158: AssertionError</failure></testcase><testcase classname="tests.test_joint_fit" name="test_joint_fit_tracks_the_generators_angles_and_flags_what_joints_cannot_see" time="34.041" /><testcase classname="tests.test_joint_fit" name="test_streams_fit_each_sequence_like_one_alone" time="27.911" /><testcase classname="tests.test_recognition_train" name="test_it_learns_the_lower_body_labels" time="42.651" /><testcase classname="tests.test_recognition_model" name="test_shapes[act-mask]" time="2.861"><failure message="AssertionError: &#10;Arrays are not equal&#10;&#10;Mismatched elements: 21 / 21 (100%)&#10;First 5 mismatches are at indices:&#10; [0, 0]: 0.6510871052742004 (ACTUAL), 0.6510732173919678 (DESIRED)&#10; [0, 1]: 0.019224751740694046 (ACTUAL), 0.01938258856534958 (DESIRED)&#10; [0, 2]: 0.46967175602912903 (ACTUAL), 0.46980246901512146 (DESIRED)&#10; [0, 3]: 0.972539484500885 (ACTUAL), 0.9726629257202148 (DESIRED)&#10; [0, 4]: -0.08050265163183212 (ACTUAL), -0.0804237425327301 (DESIRED)&#10;Max absolute difference among violations: 0.00033277&#10;Max relative difference among violations: 0.00814323&#10; ACTUAL: array([[ 0.651087,  0.019225,  0.469672,  0.972539, -0.080503,  0.402059,&#10;         0.036779],&#10;       [ 0.148893, -0.811986,  0.381796,  0.060072,  0.596634,  0.133371,...&#10; DESIRED: array([[ 0.651073,  0.019383,  0.469802,  0.972663, -0.080424,  0.40207 ,&#10;         0.036688],&#10;       [ 0.148728, -0.812017,  0.3817  ,  0.059742,  0.596595,  0.133182,...">models = {'act': (ModelConfig(variant='act', window=20, num_inputs=12, num_classes=7, d_model=64, num_heads=1, num_layers=4, ml..., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.], dtype=float32)}, ...}, ...})}
variant = 'act-mask'

    @pytest.mark.parametrize("variant", VARIANTS)
    def test_shapes(models, variant):
        cfg, params = models[variant]
        x = jax.random.normal(jax.random.key(3), (B, cfg.window, F))
        logits = _apply(cfg, params, x)
        assert logits.shape == ((B, cfg.window, C) if cfg.per_step else (B, C))
        last = window_logits(params, cfg, x)
        assert last.shape == (B, C)
&gt;       np.testing.assert_array_equal(np.asarray(last), np.asarray(logits if variant == "act" else logits[:, -1]))
E       AssertionError: 
E       Arrays are not equal
E       
E       Mismatched elements: 21 / 21 (100%)
E       First 5 mismatches are at indices:
E        [0, 0]: 0.6510871052742004 (ACTUAL), 0.6510732173919678 (DESIRED)
E        [0, 1]: 0.019224751740694046 (ACTUAL), 0.01938258856534958 (DESIRED)
E        [0, 2]: 0.46967175602912903 (ACTUAL), 0.46980246901512146 (DESIRED)
E        [0, 3]: 0.972539484500885 (ACTUAL), 0.9726629257202148 (DESIRED)
E        [0, 4]: -0.08050265163183212 (ACTUAL), -0.0804237425327301 (DESIRED)
E       Max absolute difference among violations: 0.00033277
E       Max relative difference among violations: 0.00814323
E        ACTUAL: array([[ 0.651087,  0.019225,  0.469672,  0.972539, -0.080503,  0.402059,
E                0.036779],
E              [ 0.148893, -0.811986,  0.381796,  0.060072,  0.596634,  0.133371,...
E        DESIRED: array([[ 0.651073,  0.019383,  0.469802,  0.972663, -0.080424,  0.40207 ,
E                0.036688],
E              [ 0.148728, -0.812017,  0.3817  ,  0.059742,  0.596595,  0.133182,...

tests/test_recognition_model.py:158: AssertionError</failure></testcase><testcase classname="tests.test_recognition_model" name="test_shapes[sar]" time="2.989"><failure message="AssertionError: &#10;Arrays are not equal&#10;&#10;Mismatched elements: 14 / 21 (66.7%)&#10;First 5 mismatches are at indices:&#10; [0, 0]: 0.36559969186782837 (ACTUAL), 0.3659832775592804 (DESIRED)&#10; [0, 1]: -0.35906311869621277 (ACTUAL), -0.3591592311859131 (DESIRED)&#10; [0, 2]: 0.14744403958320618 (ACTUAL), 0.14769282937049866 (DESIRED)&#10; [0, 3]: -0.1668681800365448 (ACTUAL), -0.1667083501815796 (DESIRED)&#10; [0, 4]: 0.3837781548500061 (ACTUAL), 0.3841068148612976 (DESIRED)&#10;Max absolute difference among violations: 0.00038359&#10;Max relative difference among violations: 0.00168451&#10; ACTUAL: array([[ 0.3656  , -0.359063,  0.147444, -0.166868,  0.383778,  0.366146,&#10;         0.286919],&#10;       [ 0.545794,  0.725892, -0.892998, -0.313229,  0.294788, -0.364291,...&#10; DESIRED: array([[ 0.365983, -0.359159,  0.147693, -0.166708,  0.384107,  0.365978,&#10;         0.287194],&#10;       [ 0.545794,  0.725892, -0.892998, -0.313229,  0.294788, -0.364291,...">models = {'act': (ModelConfig(variant='act', window=20, num_inputs=12, num_classes=7, d_model=64, num_heads=1, num_layers=4, ml..., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.], dtype=float32)}, ...}, ...})}
variant = 'sar'

    @pytest.mark.parametrize("variant", VARIANTS)
    def test_shapes(models, variant):
        cfg, params = models[variant]
        x = jax.random.normal(jax.random.key(3), (B, cfg.window, F))
        logits = _apply(cfg, params, x)
        assert logits.shape == ((B, cfg.window, C) if cfg.per_step else (B, C))
        last = window_logits(params, cfg, x)
        assert last.shape == (B, C)
&gt;       np.testing.assert_array_equal(np.asarray(last), np.asarray(logits if variant == "act" else logits[:, -1]))
E       AssertionError: 
E       Arrays are not equal
E       
E       Mismatched elements: 14 / 21 (66.7%)
E       First 5 mismatches are at indices:
E        [0, 0]: 0.36559969186782837 (ACTUAL), 0.3659832775592804 (DESIRED)
E        [0, 1]: -0.35906311869621277 (ACTUAL), -0.3591592311859131 (DESIRED)
E        [0, 2]: 0.14744403958320618 (ACTUAL), 0.14769282937049866 (DESIRED)
E        [0, 3]: -0.1668681800365448 (ACTUAL), -0.1667083501815796 (DESIRED)
E        [0, 4]: 0.3837781548500061 (ACTUAL), 0.3841068148612976 (DESIRED)
E       Max absolute difference among violations: 0.00038359
E       Max relative difference among violations: 0.00168451
E        ACTUAL: array([[ 0.3656  , -0.359063,  0.147444, -0.166868,  0.383778,  0.366146,
E                0.286919],
E              [ 0.545794,  0.725892, -0.892998, -0.313229,  0.294788, -0.364291,...
E        DESIRED: array([[ 0.365983, -0.359159,  0.147693, -0.166708,  0.384107,  0.365978,
E                0.287194],
E              [ 0.545794,  0.725892, -0.892998, -0.313229,  0.294788, -0.364291,...

tests/test_recognition_model.py:158: AssertionError</failure></testcase><testcase classname="tests.test_recognition_model" name="test_causality[sar]" time="6.890" /><testcase classname="tests.test_recognition_model" name="test_causality[act-mask]" time="6.147" /><testcase classname="tests.test_recognition_model" name="test_causality[act-loss]" time="5.184" /><testcase classname="tests.test_joint_fit" name="test_bad_skeletons_and_settings_are_refused" time="1.548" /><testcase classname="tests.test_layout" name="test_every_group_has_a_layer" time="0.026" /><testcase classname="tests.test_layout" name="test_nothing_imports_upward" time="1.359" /><testcase classname="tests.test_layout" name="test_module_level_imports_have_no_cycle" time="0.872" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.augmenter]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.augmenter.net]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.augmenter.spec]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.augmenter.stream]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.augmenter.train]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.augmenter.weights]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.anthropometry]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.calibration]" time="0.001" /><testcase classname="tests.test_layout" name="test_every_module_imports[humar_jax.body.dofs]" time="0.154" /><testcase classname="tests.test_safe_io" name="test_sigint_swallowed_by_a_gc_callback_is_not_lost" time="0.379" /><testcase classname="tests.test_recognition_model" name="test_param_counts_about_200k_not_20k" time="1.526" /><testcase classname="tests.test_safe_io" name="test_sigint_after_the_outputs_are_complete_does_not_fail_the_command" time="0.001" /><testcase classname="tests.test_safe_io" name="test_ctrl_c_stops_synth_with_130_and_leaves_nothing" time="21.481" /><testcase classname="tests.test_recognition_model" name="test_predict_last_compiles_once_per_shape" time="15.450" /><testcase classname="tests.test_fused" name="test_the_scan_equals_the_stage_by_stage_path" time="131.330"><failure message="AssertionError: &#10;Not equal to tolerance rtol=1e-07, atol=0.0001&#10;&#10;Mismatched elements: 35 / 1400 (2.5%)&#10;First 5 mismatches are at indices:&#10; [43, 0]: 0.19067548215389252 (ACTUAL), 0.19126950204372406 (DESIRED)&#10; [43, 5]: 0.7153728604316711 (ACTUAL), 0.714851975440979 (DESIRED)&#10; [44, 5]: 0.8488844037055969 (ACTUAL), 0.849152147769928 (DESIRED)&#10; [44, 6]: 0.11318198591470718 (ACTUAL), 0.11292769759893417 (DESIRED)&#10; [45, 5]: 0.7264453768730164 (ACTUAL), 0.7266034483909607 (DESIRED)&#10;Max absolute difference among violations: 0.00059402&#10;Max relative difference among violations: 0.003421&#10; ACTUAL: array([[9.526203e-01, 2.625421e-02, 9.780792e-04, ..., 2.291014e-03,&#10;        1.026609e-02, 6.715383e-03],&#10;       [9.526203e-01, 2.625421e-02, 9.780792e-04, ..., 2.291014e-03,...&#10; DESIRED: array([[9.526589e-01, 2.622504e-02, 9.773179e-04, ..., 2.289420e-03,&#10;        1.026285e-02, 6.712067e-03],&#10;       [9.526589e-01, 2.622504e-02, 9.773179e-04, ..., 2.289420e-03,...">setup = {'ds': &lt;humar_jax.synth.files.SynthDataset object at 0x7f0a697bed80&gt;, 'rec': Recognizer(spec=LabelSpec(groups=(LabelGr...    0.64444256, 0.42798126, 0.48262966, 0.24637046, 0.60918313,
       0.6572125 , 0.49557927], dtype=float32)))), ...}
fused_run = (FrameOutput(kp_world_m=array([[[ 2.0805770e-01, -3.3952162e-01,  1.5119134e+00],
        [           nan,            ...    [nan, nan, nan],
       [nan, nan, nan],
       [nan, nan, nan],
       [nan, nan, nan]], dtype=float32)), (0, 15))

    def test_the_scan_equals_the_stage_by_stage_path(setup, fused_run):
        from humar_jax.pipeline.derived import DerivedConfig, derive_trial
        from humar_jax.pipeline.recognize import recognize_trial
    
        s, tr = setup, setup["trial"]
        out, window = fused_run
        de = derive_trial(tr, s["ds"].rig(), s["subj"], s["aug"], DerivedConfig(fill_max_gap_s=0.0))
        ref = recognize_trial(s["rec"], tr, de, s["ds"].rate_hz)
        assert tuple(window) == tuple(de["static_window"])
        _finite_equal(out.kp_world_m, de["jcp_tri_m"], 1e-5)
        np.testing.assert_array_equal(out.kp_valid, de["jcp_tri_valid"])
        _finite_equal(out.markers_world_m, de["markers_aug_m"], 1e-5)
        # IK: the objective agrees to 1e-5 m; the angles too except along the flat directions of the
        # fit (a forearm's pronation seen by two wrist markers), where two compiled float32 programs
        # stop at different points of the valley (measured: 99 % of angles within 1e-5 rad, the
        # worst 0.03 rad, docs/pipeline.md)
        _finite_equal(out.ik_rms_m, de["ik_rms_m"], 1e-5)
        dq = np.abs(out.q_rad - de["ik_q_rad"])
        assert np.percentile(dq, 95) &lt;= 1e-5 and np.median(np.abs(out.root - de["ik_root"])) &lt;= 1e-5
        for i, g in enumerate(s["rec"].spec.groups):
&gt;           np.testing.assert_allclose(out.probs[i], ref[g.name]["probs"], atol=1e-4)
E           AssertionError: 
E           Not equal to tolerance rtol=1e-07, atol=0.0001
E           
E           Mismatched elements: 35 / 1400 (2.5%)
E           First 5 mismatches are at indices:
E            [43, 0]: 0.19067548215389252 (ACTUAL), 0.19126950204372406 (DESIRED)
E            [43, 5]: 0.7153728604316711 (ACTUAL), 0.714851975440979 (DESIRED)
E            [44, 5]: 0.8488844037055969 (ACTUAL), 0.849152147769928 (DESIRED)
E            [44, 6]: 0.11318198591470718 (ACTUAL), 0.11292769759893417 (DESIRED)
E            [45, 5]: 0.7264453768730164 (ACTUAL), 0.7266034483909607 (DESIRED)
E           Max absolute difference among violations: 0.00059402
E           Max relative difference among violations: 0.003421
E            ACTUAL: array([[9.526203e-01, 2.625421e-02, 9.780792e-04, ..., 2.291014e-03,
E                   1.026609e-02, 6.715383e-03],
E                  [9.526203e-01, 2.625421e-02, 9.780792e-04, ..., 2.291014e-03,...
E            DESIRED: array([[9.526589e-01, 2.622504e-02, 9.773179e-04, ..., 2.289420e-03,
E                   1.026285e-02, 6.712067e-03],
E                  [9.526589e-01, 2.622504e-02, 9.773179e-04, ..., 2.289420e-03,...

tests/test_fused.py:56: AssertionError</failure></testcase><testcase classname="tests.test_recognition_train" name="test_one_group_of_ten_labels_trains_unchanged" time="24.942" /><testcase classname="tests.test_recognition_model" name="test_loss_per_variant_and_large_inputs[act]" time="35.817" /><testcase classname="tests.test_recognition_features" name="test_relative_pelvis_ignores_any_rigid_motion_of_the_scene" time="0.019" /><testcase classname="tests.test_recognition_features" name="test_standard_pose_is_the_standard_body_posed_by_the_angles" time="2.479" /><testcase classname="tests.test_safe_io" name="test_ctrl_c_after_a_clean_finish_exits_0" time="3.907" /><testcase classname="tests.test_recognition_features" name="test_input_kinds_listed_once" time="0.001" /><testcase classname="tests.test_recognition_features" name="test_joint_fit_is_rotation_equivariant_on_a_real_clip" time="56.715" /><testcase classname="tests.test_safe_io" name="test_numpy_only_modules_import_no_jax" time="0.648" /><testcase classname="tests.test_skeleton_concat" name="test_streams_keep_every_clip_exactly_and_label_the_gaps" time="0.158" /><testcase classname="tests.test_skeleton_concat" name="test_concat_refuses_bad_options" time="0.066" /><testcase classname="tests.test_skeleton_concat" name="test_detection_delays_hand_counted" time="0.160" /><testcase classname="tests.test_skeleton_recognition" name="test_derive_fits_the_kinect_joints_and_reports_what_they_cannot_see" time="40.819" /><testcase classname="tests.test_recognition_train" name="test_checkpoint_refuses_damage" time="9.942" /><testcase classname="tests.test_recognition_train" name="test_nan_inputs_are_flagged_and_outputs_stay_finite" time="3.511" /><testcase classname="tests.test_recognition_model" name="test_loss_per_variant_and_large_inputs[act-loss]" time="30.322" /><testcase classname="tests.test_recognition_train" name="test_cli_train_eval_and_bad_input" time="71.470" /><testcase classname="tests.test_fused" name="test_the_step_is_one_program_without_host_callbacks" time="2.822" /><testcase classname="tests.test_fused" name="test_live_style_stepping_calibrates_on_the_standing_start_and_labels" time="28.262" /><testcase classname="tests.test_run_cli" name="test_run_writes_every_output_and_matches_pose2sim_and_opensim" time="66.339" /><testcase classname="tests.test_run_cli" name="test_bad_input_is_refused_and_loses_nothing" time="0.253" /><testcase classname="tests.test_run_cli" name="test_run_on_two_real_videos_writes_the_overlay" time="0.576"><skipped type="pytest.skip" message="BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7fed288181a0&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`">/work/main/tests/test_run_cli.py:95: BlazePose models not installable here: could not download mediapipe==0.10.14 with pip (WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) after connection broken by 'NewConnectionError('&lt;pip._vendor.urllib3.connection.HTTPSConnection object at 0x7fed288181a0&gt;: Failed to establish a new connection: [Errno -3] Temporary failure in name resolution')': /simple/mediapipe/ | ERROR: Could not find a version that satisfies the requirement mediapipe==0.10.14 (from versions: none) | ERROR: No matching distribution found for mediapipe==0.10.14); download it elsewhere (pip download --no-deps mediapipe==0.10.14) and run `humar pose install --from DIR`</skipped></testcase><testcase classname="tests.test_skeleton_recognition" name="test_train_and_eval_take_a_skeleton_dataset_unchanged" time="47.009" /><testcase classname="tests.test_safe_io" name="test_a_full_disk_leaves_the_old_file_and_no_temporary" time="0.015" /><testcase classname="tests.test_safe_io" name="test_staged_outputs_are_all_or_nothing" time="0.004" /><testcase classname="tests.test_safe_io" name="test_a_full_disk_under_nested_writers_names_the_output_not_a_temporary[write]" time="0.003" /><testcase classname="tests.test_safe_io" name="test_a_full_disk_under_nested_writers_names_the_output_not_a_temporary[fsync]" time="0.003" /><testcase classname="tests.test_safe_io" name="test_a_writer_handed_a_staged_temporary_writes_it_directly" time="0.004" /><testcase classname="tests.test_safe_io" name="test_ctrl_c_during_the_renames_completes_them_and_waits_for_the_next_checkpoint" time="0.179" /><testcase classname="tests.test_skeleton_streams" name="test_writer_checks_before_writing[&lt;lambda&gt;-labels_action holds]" time="0.003" /><testcase classname="tests.test_skeleton_streams" name="test_writer_checks_before_writing[&lt;lambda&gt;-strictly increasing]" time="0.003" /><testcase classname="tests.test_skeleton_streams" name="test_writer_checks_before_writing[&lt;lambda&gt;-time_s must have the shape]" time="0.003" /><testcase classname="tests.test_skeleton_streams" name="test_writer_checks_before_writing[&lt;lambda&gt;-beyond]" time="0.003" /><testcase classname="tests.test_skeleton_streams" name="test_writer_checks_before_writing[&lt;lambda&gt;-no trials]" time="0.002" /><testcase classname="tests.test_skeleton_streams" name="test_reader_refuses_other_schemas_versions_and_broken_trials" time="0.001"><error message="failed on setup with &quot;worker 'gw0' crashed while running 'tests/test_skeleton_streams.py::test_reader_refuses_other_schemas_versions_and_broken_trials'&quot;">worker 'gw0' crashed while running 'tests/test_skeleton_streams.py::test_reader_refuses_other_schemas_versions_and_broken_trials'</error></testcase><testcase classname="tests.test_recognition_features" name="test_time_scale_reads_only_the_windows_own_trial_ending_at_its_frame" time="4.087" /><testcase classname="tests.test_recognition_model" name="test_loss_per_variant_and_large_inputs[act-mask]" time="22.637" /><testcase classname="tests.test_recognition_metrics" name="test_frame_metrics_match_sklearn[0-300-7-absent0]" time="0.048" /><testcase classname="tests.test_recognition_metrics" name="test_frame_metrics_match_sklearn[1-500-10-absent1]" time="0.030" /><testcase classname="tests.test_recognition_metrics" name="test_frame_metrics_match_sklearn[2-2000-17-absent2]" time="0.064" /><testcase classname="tests.test_recognition_metrics" name="test_frame_metrics_match_sklearn[3-40-17-absent3]" time="0.028" /><testcase classname="tests.test_recognition_metrics" name="test_frame_metrics_match_sklearn[4-200000-17-absent4]" time="2.329" /><testcase classname="tests.test_fused" name="test_vmapped_streams_equal_single_streams" time="53.830" /><testcase classname="tests.test_recognition_metrics" name="test_multiclass_average_precision_when_every_class_occurs" time="0.018" /><testcase classname="tests.test_recognition_metrics" name="test_average_precision_ties_hand_worked" time="0.003" /><testcase classname="tests.test_recognition_metrics" name="test_perfect_and_worst_classifier" time="0.010" /><testcase classname="tests.test_recognition_metrics" name="test_argmax_ties_take_the_first_class" time="0.001" /><testcase classname="tests.test_recognition_metrics" name="test_class_ids_map_labels_to_columns" time="0.005" /><testcase classname="tests.test_recognition_metrics" name="test_frame_metrics_refuse_bad_input[args0-num_classes]" time="0.001" /><testcase classname="tests.test_recognition_metrics" name="test_frame_metrics_refuse_bad_input[args1-0..2]" time="0.001" /><testcase classname="tests.test_recognition_metrics" name="test_frame_metrics_refuse_bad_input[args2-frames]" time="0.193" /><testcase classname="tests.test_recognition_model" name="test_loss_per_variant_and_large_inputs[sar]" time="25.052" /><testcase classname="tests.test_skeleton_streams" name="test_joint_sets_registered_with_one_naming" time="0.009" /><testcase classname="tests.test_skeleton_streams" name="test_kinect_v1_tree_is_msr_body_model" time="0.061"><skipped type="pytest.skip" message="real data file not found: /work/main/.gpu/dataA/msr_action3d/body_model.mat">/work/main/tests/conftest.py:62: real data file not found: /work/main/.gpu/dataA/msr_action3d/body_model.mat</skipped></testcase><testcase classname="tests.test_skeleton_streams" name="test_round_trip" time="0.018" /><testcase classname="tests.test_skeleton_streams" name="test_overwrite_replaces_only_a_dataset_of_this_format" time="0.016" /><testcase classname="tests.test_skeleton_streams" name="test_writer_checks_before_writing[&lt;lambda&gt;-fps must be0]" time="0.002" /><testcase classname="tests.test_skeleton_streams" name="test_writer_checks_before_writing[&lt;lambda&gt;-fps must be1]" time="0.002" /><testcase classname="tests.test_skeleton_streams" name="test_writer_checks_before_writing[&lt;lambda&gt;-joints_m must be float]" time="0.003" /><testcase classname="tests.test_skeleton_streams" name="test_writer_checks_before_writing[&lt;lambda&gt;-unknown skeleton]" time="0.002" /><testcase classname="tests.test_skeleton_streams" name="test_writer_checks_before_writing[&lt;lambda&gt;-unknown manifest fields]" time="0.002" /><testcase classname="tests.test_skeleton_streams" name="test_writer_checks_before_writing[&lt;lambda&gt;-must be unique]" time="0.002" /><testcase classname="tests.test_skeleton_streams" name="test_writer_checks_before_writing[&lt;lambda&gt;-file name]" time="0.002" /><testcase classname="tests.test_skeleton_streams" name="test_writer_checks_before_writing[&lt;lambda&gt;-valid must be False exactly]" time="0.220" /><testcase classname="tests.test_recognition_train" name="test_a_checkpoint_with_other_labels_is_refused" time="7.024" /><testcase classname="tests.test_recognition_model" name="test_padding_excluded_from_loss" time="5.286" /><testcase classname="tests.test_rtmpose" name="test_crop_affine_is_opencvs_and_uncrop_inverts_it" time="0.017" /><testcase classname="tests.test_rtmpose" name="test_decode_simcc_closed_form" time="0.001" /><testcase classname="tests.test_rtmpose" name="test_whole_chain_through_a_tiny_onnx_with_known_outputs" time="0.188" /><testcase classname="tests.test_rtmpose" name="test_model_files_that_are_not_rtmpose_are_refused" time="0.186" /><testcase classname="tests.test_skeleton_streams" name="test_label_file_errors[wave: 6 2\n-labels_s01.txt:1: the interval 6 2 starts after it ends]" time="0.002" /><testcase classname="tests.test_skeleton_streams" name="test_label_file_errors[wave 0 5\n-labels_s01.txt:1: 'wave 0 5' is not a label line]" time="0.002" /><testcase classname="tests.test_skeleton_streams" name="test_label_file_errors[wave: 0 five\n-labels_s01.txt:1: .* is not a label line]" time="0.002" /><testcase classname="tests.test_skeleton_streams" name="test_label_boundary_frame_goes_to_the_later_interval" time="0.003" /><testcase classname="tests.test_skeleton_streams" name="test_label_files_matched_by_name" time="0.004" /><testcase classname="tests.test_skeleton_streams" name="test_csv_streams" time="0.006" /><testcase classname="tests.test_skeleton_streams" name="test_cli_imports_and_loads" time="0.104" /><testcase classname="tests.test_skeleton_streams" name="test_cli_refuses_bad_input_and_writes_nothing" time="0.282" /><testcase classname="tests.test_recognition_model" name="test_config_errors[changes0-variant]" time="0.948" /><testcase classname="tests.test_static_window" name="test_a_clean_first_window_is_taken_as_it_is" time="10.483" /><testcase classname="tests.test_fused" name="test_faulty_frames_are_flagged_and_never_crash" time="0.379" /><testcase classname="tests.test_fused" name="test_configuration_errors_are_clear" time="0.067" /><testcase classname="tests.test_fused" name="test_pelvis_relative_inputs_are_computed_in_the_step" time="66.226" /><testcase classname="tests.test_static_window" name="test_no_usable_window_gives_one_specific_error" time="12.364" /><testcase classname="tests.test_static_window" name="test_garbage_first_1_5_s_moves_the_window_forward" time="1.367" /><testcase classname="tests.test_synth_data" name="test_gaussian_part_has_the_documented_std_and_ar1_correlation" time="0.608" /><testcase classname="tests.test_synth_data" name="test_dropout_and_swap_rates_match_the_documented_rates_per_second" time="0.271" /><testcase classname="tests.test_synth_data" name="test_shared_part_is_a_3d_offset_with_the_documented_std" time="3.023" /><testcase classname="tests.test_synth_data" name="test_points_outside_the_image_or_behind_the_camera_get_zero_confidence" time="0.005" /><testcase classname="tests.test_synth_data" name="test_keypoint_behind_the_torso_is_occluded_and_low_confidence" time="0.003" /><testcase classname="tests.test_synth_data" name="test_swap_episodes_exchange_left_and_right" time="0.015" /><testcase classname="tests.test_synth_data" name="test_same_seed_gives_identical_arrays_and_another_seed_does_not" time="4.440" /><testcase classname="tests.test_synth_data" name="test_manifest_and_lazy_trials" time="2.300" /><testcase classname="tests.test_synth_data" name="test_other_schema_version_is_refused" time="0.309" /><testcase classname="tests.test_ik" name="test_box_lm_matches_lsq_linear[0]" time="1.456" /><testcase classname="tests.test_ik" name="test_box_lm_matches_lsq_linear[1]" time="0.589" /><testcase classname="tests.test_ik" name="test_box_lm_matches_lsq_linear[2]" time="0.650" /><testcase classname="tests.test_ik" name="test_converged_flag_is_true_only_near_the_optimum[3]" time="18.428" /><testcase classname="tests.test_ik" name="test_converged_flag_is_true_only_near_the_optimum[4]" time="12.506" /><testcase classname="tests.test_ik" name="test_damping_stays_bounded_in_float32_when_every_step_is_rejected" time="1.066" /><testcase classname="tests.test_ik" name="test_box_lm_float32_reaches_float32_precision" time="1.030" /><testcase classname="tests.test_ik" name="test_box_lm_nonlinear_matches_scipy_trf" time="6.062" /><testcase classname="tests.test_ik" name="test_analytic_jacobian_equals_autodiff" time="19.916" /><testcase classname="tests.test_ik" name="test_round_trip_noise_free" time="19.924" /><testcase classname="tests.test_ik" name="test_round_trip_with_noise" time="0.215" /><testcase classname="tests.test_ik" name="test_joint_limits_respected" time="0.172" /><testcase classname="tests.test_ik" name="test_nan_markers_are_ignored" time="0.390" /><testcase classname="tests.test_ik" name="test_ik_of_mirrored_motion_gives_mirrored_angles" time="0.171" /><testcase classname="tests.test_ik" name="test_streams_equal_sequences" time="11.308" /><testcase classname="tests.test_ik" name="test_cli_round_trip[y]" time="3.971" /><testcase classname="tests.test_ik" name="test_cli_round_trip[z]" time="1.340" /></testsuite></testsuites>