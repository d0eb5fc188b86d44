"""The hand-made mutants of the mutation check (``tools/mutation.py``), as data.

Each mutant replaces one exact snippet (it must occur exactly once in its file:
``tests/test_mutation_list.py`` checks that on the current tree, so the list cannot rot
silently) and names the tests that should catch it: pytest node ids (or files), optionally
narrowed by a ``-k`` expression. Selections are narrow so that a mutant runs in well under a
minute; a mutant of a numba kernel file (``_*_kernels.py``) recompiles that file first (10-60 s).

``equivalent`` is set (with why) for a mutant that no test can kill because it changes no
behaviour; such a mutant is listed but not run, and not counted.

The first seven are the survivors of the check reported in issue 17 (every test passed with
them); ``tests/test_boundaries.py`` pins their boundaries.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Mutant:
    """One mutant: replace ``original`` (exactly once in ``file``) with ``replacement``."""

    id: str
    file: str
    original: str
    replacement: str
    description: str
    tests: tuple[str, ...]
    k: str = ""
    equivalent: str = ""


B = "tests/test_boundaries.py"
VOTING_K = "triplex/processors/_voting_kernels.py"
GLRT_K = "triplex/sensors/_glrt_kernels.py"
MONITOR_K = "triplex/sensors/_plane1_kernels.py"  # the decision code, beside the step
KALMAN_K = "triplex/sensors/_kalman_kernels.py"
SERVO_K = "triplex/actuators/_servovalve_kernels.py"
HEALTH_K = "triplex/_health_kernels.py"

MUTANTS: tuple[Mutant, ...] = (
    # -- the seven survivors of issue 17 ----------------------------------------------------
    Mutant(
        "voter-flag-ge",
        VOTING_K,
        "abs(y[i] - y[j]) > threshold",
        "abs(y[i] - y[j]) >= threshold",
        "voter: a word difference of exactly the threshold flags the pair (eq. 15 is >)",
        (f"{B}::test_the_voter_flags_a_pair_only_beyond_the_threshold",),
    ),
    Mutant(
        "parity-flag-ge",
        "triplex/processors/parity.py",
        "np.abs(p) > th",
        "np.abs(p) >= th",
        "parity_flags: |P| equal to the threshold is flagged (eq. 15 is >)",
        (f"{B}::test_the_parity_flags_are_strictly_beyond_the_threshold",),
    ),
    Mutant(
        "glr-alarm-gt",
        GLRT_K,
        "if not alarm[row] and stat[row] >= threshold:",
        "if not alarm[row] and stat[row] > threshold:",
        "GLR: a statistic equal to epsilon does not alarm (eq. 11 is >=)",
        (f"{B}::test_the_glr_alarms_at_a_statistic_equal_to_its_threshold",),
    ),
    Mutant(
        "coil-current-2x",
        SERVO_K,
        "abs(current[j] - demand) > current_threshold",
        "abs(current[j] - demand) > 2.0 * current_threshold",
        "servovalve: the in-lane coil-current check at twice its threshold",
        (f"{B}::test_the_coil_current_check_trips_just_beyond_its_threshold",),
    ),
    Mutant(
        "stuck-lsb-gt",
        "triplex/processors/_output_check_kernels.py",
        "and abs(meant[r, j] - intended_then[r, j]) >= stuck_lsb",
        "and abs(meant[r, j] - intended_then[r, j]) > stuck_lsb",
        "stuck read-back: the intended word must move more than stuck_lsb (rule: >=)",
        (f"{B}::test_a_stuck_word_is_judged_once_the_intended_one_moved_stuck_lsb",),
    ),
    Mutant(
        "outvoted-same-sample-gt",
        MONITOR_K,
        "(isolated_at[r, s2] >= onset[r, j])",
        "(isolated_at[r, s2] > onset[r, j])",
        "plane 1: an isolation at the very sample another sensor began to fail stands",
        (f"{B}::test_an_isolation_at_the_sample_another_sensor_began_to_fail_cannot_stand",),
    ),
    Mutant(
        "sweep-child",
        "triplex/campaign/plan.py",
        "_SWEEP_CHILD = 2",
        "_SWEEP_CHILD = 1",
        "campaign: random sweep values drawn from the run's second SeedSequence child",
        (f"{B}::test_the_sweep_draws_are_the_third_child_of_the_run_seed",),
    ),
    # -- plane 2: the voting node (kernel) and the parity equations -------------------------
    Mutant(
        "voter-persistence-gt",
        VOTING_K,
        "if counts[r, i] >= persistence:",
        "if counts[r, i] > persistence:",
        "voter: a miscompare isolates one frame after `persistence`",
        ("tests/test_voting.py::test_isolation_needs_persistence_and_latches",),
    ),
    Mutant(
        "voter-omission-gt",
        VOTING_K,
        "om_counts[r, i] >= persistence and not isolated[r, i]",
        "om_counts[r, i] > persistence and not isolated[r, i]",
        "voter: an omission isolates one frame late",
        ("tests/test_voting.py",),
        "omission or omitted or missing",
    ),
    Mutant(
        "voter-paper-isolation",
        VOTING_K,
        "lk[0] = f1 and f3 and not f2 and three",
        "lk[0] = f1 and not f2 and three",
        "voter: channel 1 blamed on F1 alone (eq. 16 as printed)",
        ("tests/test_voting.py::test_status_truth_table_three_in_service",),
    ),
    Mutant(
        "voter-undecided-gt",
        VOTING_K,
        "if undecided_n[r] >= persistence or n_in == 0:",
        "if undecided_n[r] > persistence or n_in == 0:",
        "voter: FAILED latches one frame late",
        ("tests/test_voting.py::test_second_disagreement_fails_safe_and_latches",),
    ),
    Mutant(
        "voter-mid-min",
        VOTING_K,
        "mid = max(lo, min(hi, y[2]))",
        "mid = min(lo, min(hi, y[2]))",
        "voter: the mid value becomes the minimum",
        ("tests/test_voting.py::test_status_truth_table_three_in_service",),
    ),
    Mutant(
        "voter-two-blame-none",
        VOTING_K,
        "two_disagree = n_use == 2 and not failed[r] and (f1 or f2 or f3)",
        "two_disagree = False",
        "voter: two words left that disagree are not an undecided node",
        ("tests/test_voting.py::test_second_disagreement_fails_safe_and_latches",),
    ),
    Mutant(
        "voter-no-simplex",
        VOTING_K,
        "simplex = n_in == 1 and n_now == 1",
        "simplex = False",
        "voter: the last channel after two isolations never runs alone",
        ("tests/test_voting.py",),
        "simplex or omission or omitted",
    ),
    Mutant(
        "parity-no-abs",
        "triplex/processors/parity.py",
        "np.abs(p) > th",
        "p > th",
        "parity_flags: eq. 15 as printed (a negative deviation is never flagged)",
        ("tests/test_parity.py",),
    ),
    Mutant(
        "parity-isolate-paper",
        "triplex/processors/parity.py",
        "np.stack([f1 & f3 & ~f2,",
        "np.stack([f1 & ~f2,",
        "isolate: L1 = F1 & ~F2 (eq. 16 as printed)",
        ("tests/test_parity.py::test_isolate_truth_table",),
    ),
    # -- plane 1: GLR kernels, Kalman kernels, the monitor kernel ----------------------------
    Mutant(
        "glr-newest-candidate",
        GLRT_K,
        "s0, s1 = max(0, slot0 - hi_age), slot0 - min_age + 1",
        "s0, s1 = max(0, slot0 - hi_age), slot0 - min_age",
        "GLR kernel: the youngest candidate jump time is skipped",
        ("tests/test_glrt.py::test_streaming_equals_naive_recomputation",),
    ),
    Mutant(
        "glr-jump-time",
        GLRT_K,
        "stat[row] = best\n        theta[row] = k - age\n        for j in range(p):",
        "stat[row] = best\n        theta[row] = k - age + 1\n        for j in range(p):",
        "GLR kernel: the estimated jump time one sample late",
        ("tests/test_glrt.py::test_streaming_equals_naive_recomputation",),
    ),
    Mutant(
        "glr-variance-log",
        GLRT_K,
        "return n * (lm - 1.0 - np.log(lm))",
        "return n * (lm - 1.0 - 0.5 * np.log(lm))",
        "variance GLR kernel: the log-likelihood ratio's log term halved",
        (
            "tests/test_kernels.py::test_variance_glr_batch_equals_runs_alone_and_the_full_evaluation",
        ),
    ),
    Mutant(
        "glr-variance-prune-bound",
        GLRT_K,
        "if q < np.inf and q <= r * (x + n):",
        "if q < np.inf and q <= 2.0 * r * (x + n):",
        "variance GLR kernel: the pruning bound twice too tight (prunes candidates that win)",
        (
            "tests/test_kernels.py::test_variance_glr_batch_equals_runs_alone_and_the_full_evaluation",
        ),
    ),
    Mutant(
        "glr-variance-floor-gate",
        GLRT_K,
        "pruned = (q < np.inf) & (q <= floor * (x + n))",
        "pruned = (q < np.inf) & (q <= 2.0 * floor * (x + n))",
        "variance GLR kernel: the floor's gate twice too tight (skips rows that reach it)",
        (
            "tests/test_glrt.py::test_the_variance_floor_is_exact_at_and_above_it_and_below_it_elsewhere",
        ),
    ),
    Mutant(
        "glr-variance-prune-overflow",
        GLRT_K,
        "if q < np.inf and q <= r * (x + n):",
        "if q <= r * (x + n):",
        "variance GLR kernel: an overflowed pruning bound (|e| near the limit) prunes the winner",
        (
            "tests/test_contracts.py::test_the_magnitude_limit_is_taken_and_one_ulp_beyond_is_refused",
        ),
    ),
    Mutant(
        "glr-variance-hint-value",
        GLRT_K,
        "ref = max(floor, _variance_value(s_[row, hs], n_h))",
        "ref = max(floor, 1.5 * _variance_value(s_[row, hs], n_h))",
        "variance GLR kernel: the hint's reference above any candidate's value",
        ("tests/test_kernels.py::test_variance_glr_pruning_hint_changes_no_bit",),
    ),
    Mutant(
        "kalman-joseph",
        KALMAN_K,
        "return x + kg * y, ikh * pp * ikh + kg * rv * kg, y, sv, si, kg",
        "return x + kg * y, ikh * pp * ikh, y, sv, si, kg",
        "Kalman kernel (scalar): the Joseph form loses its K R K' term",
        (f"{B}::test_a_scalar_filter_matches_filterpy",),
    ),
    Mutant(
        "kalman-predict-q",
        KALMAN_K,
        "return f * x, f * p * f + q",
        "return f * x, f * p * f",
        "Kalman kernel (scalar): the prediction forgets the process noise",
        (f"{B}::test_a_scalar_filter_matches_filterpy",),
    ),
    Mutant(
        "monitor-pair-gt",
        MONITOR_K,
        "ex = stat[i] >= threshold",
        "ex = stat[i] > threshold",
        "plane 1: a pair statistic equal to the threshold does not exceed (eq. 11 is >=)",
        (f"{B}::test_a_monitor_pair_exceeds_at_a_statistic_equal_to_its_threshold",),
    ),
    Mutant(
        "monitor-persistence-gt",
        MONITOR_K,
        "alarm[r, p] = count[r, p] >= persistence",
        "alarm[r, p] = count[r, p] > persistence",
        "plane 1: a pair alarms one sample after its persistence",
        ("tests/test_sensor_monitor.py::test_a_second_fault_its_own_check_sees_leaves_simplex",),
    ),
    Mutant(
        "monitor-flat-gt",
        MONITOR_K,
        "bad_flat = flatline_samples > 0 and flat[r, j] >= flatline_samples",
        "bad_flat = flatline_samples > 0 and flat[r, j] > flatline_samples",
        "plane 1: the flat-line check one sample late",
        ("tests/test_sensor_monitor.py::test_a_flat_line_is_isolated_at_exactly_flatline_samples",),
    ),
    Mutant(
        "monitor-range-gt",
        MONITOR_K,
        "out[j] = range_limit > 0.0 and abs(y[r, j]) >= range_limit",
        "out[j] = range_limit > 0.0 and abs(y[r, j]) > range_limit",
        "plane 1: a reading exactly at the range limit is within range",
        ("tests/test_sensor_monitor.py::test_the_range_limit_at_just_below_and_just_above",),
    ),
    Mutant(
        "monitor-range-samples-gt",
        MONITOR_K,
        "bad_range = range_limit > 0.0 and over[r, j] >= range_samples",
        "bad_range = range_limit > 0.0 and over[r, j] > range_samples",
        "plane 1: the range check one sample late",
        ("tests/test_sensor_monitor.py::test_the_range_limit_at_just_below_and_just_above",),
    ),
    Mutant(
        "monitor-failed-gt",
        MONITOR_K,
        "if n_ex >= max(persistence, failed_persistence):",
        "if n_ex > max(persistence, failed_persistence):",
        "plane 1: FAILED after failed_persistence + 1 samples of the remaining pair",
        (
            "tests/test_sensor_monitor.py::"
            "test_failed_needs_the_remaining_pair_to_exceed_failed_persistence_steps",
        ),
    ),
    Mutant(
        "monitor-eq11-code6",
        MONITOR_K,
        "elif code == 6:\n            cand = 2",
        "elif code == 6:\n            cand = 1",
        "plane 1 (eq. 11): pairs 2 and 3 alarming blame sensor 2, not 3",
        ("tests/test_sensor_monitor.py::test_each_fault_kind_on_each_sensor_is_isolated",),
    ),
    Mutant(
        "monitor-value-mean",
        MONITOR_K,
        "values[r, j] = (total - y[r, j]) / 2.0",
        "values[r, j] = (total - y[r, j]) / 3.0",
        "plane 1: an isolated sensor's value is not the mean of the other two",
        ("tests/test_sensor_monitor.py",),
        "second_fault_its_own or readmits or batch",
    ),
    # -- the servovalve kernel ---------------------------------------------------------------
    Mutant(
        "wraparound-2x",
        SERVO_K,
        "abs(c_lane[j] - c_mid) > command_threshold",
        "abs(c_lane[j] - c_mid) > 2.0 * command_threshold",
        "servovalve: the command wrap-around at twice its threshold",
        (f"{B}::test_the_command_wrap_around_trips_just_beyond_its_threshold",),
    ),
    Mutant(
        "starved-off",
        SERVO_K,
        "abs(flow[j]) < 0.25 * abs(qm)",
        "abs(flow[j]) < 0.0 * abs(qm)",
        "servovalve: the starved-lane check (two latent open coils) never trips",
        (f"{B}::test_a_starved_lane_delivers_less_than_a_quarter_of_the_model",),
    ),
    Mutant(
        "starved-le",
        SERVO_K,
        "abs(flow[j]) < 0.25 * abs(qm)",
        "abs(flow[j]) <= 0.25 * abs(qm)",
        "servovalve: a lane delivering exactly a quarter of the model's flow is starved",
        (f"{B}::test_a_starved_lane_delivers_less_than_a_quarter_of_the_model",),
    ),
    Mutant(
        "starved-model-ge",
        SERVO_K,
        "active[j] and abs(qm) > threshold:",
        "active[j] and abs(qm) >= threshold:",
        "servovalve: the starved-lane check on at a model flow of exactly the threshold",
        (f"{B}::test_a_starved_lane_delivers_less_than_a_quarter_of_the_model",),
    ),
    Mutant(
        "servo-confirm-gt",
        SERVO_K,
        "trip = cnt >= confirmation",
        "trip = cnt > confirmation",
        "servovalve: a lane shut down one sample after its confirmation",
        (f"{B}::test_the_lane_confirmation_count_to_the_sample",),
    ),
    Mutant(
        "servo-leak-gt",
        SERVO_K,
        "trip = cnt >= leak * confirmation",
        "trip = cnt > leak * confirmation",
        "servovalve (leaky count): a lane shut down one step late",
        (f"{B}::test_the_lane_confirmation_count_to_the_sample",),
    ),
    Mutant(
        "servo-leak-down",
        SERVO_K,
        "max(count[r, j] - 1, 0)",
        "max(count[r, j] - 2, 0)",
        "servovalve (leaky count): a passing sample takes 2 off the count, not 1",
        (f"{B}::test_the_lane_confirmation_count_to_the_sample",),
    ),
    Mutant(
        "servo-rescale",
        SERVO_K,
        "scale = 3.0 / max(n_active, 1) if rescale_gain else 1.0",
        "scale = 2.0 / max(n_active, 1) if rescale_gain else 1.0",
        "servovalve: the gain rescaled by 2/n after a shutdown, not 3/n",
        (
            "tests/test_servovalve.py::test_step_response_is_exact_first_order_with_static_spool",
            "tests/test_servovalve.py::test_tracking_unchanged_after_shutdowns",
        ),
    ),
    Mutant(
        "servo-rk4-weight",
        SERVO_K,
        "yy = yy + (h / 6.0) * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)",
        "yy = yy + (h / 6.0) * (k1y + 2.0 * k2y + 2.0 * k3y + 2.0 * k4y)",
        "servovalve: a wrong RK4 weight on the actuator state",
        ("tests/test_servovalve.py::test_step_matches_solve_ivp_of_dynamics",),
    ),
    # -- the channels: the stuck read-back ----------------------------------------------------
    Mutant(
        "stuck-frames-gt",
        "triplex/processors/_output_check_kernels.py",
        "and unchanged[r, j] >= stuck_frames",
        "and unchanged[r, j] > stuck_frames",
        "stuck read-back: a word withheld one frame late",
        (f"{B}::test_a_stuck_word_is_judged_once_the_intended_one_moved_stuck_lsb",),
    ),
    Mutant(
        "stuck-rail-zero",
        "triplex/processors/_output_check_kernels.py",
        "and now[r, j] > 0",
        "and now[r, j] >= 0",
        "stuck read-back: a word saturated at the bottom rail is judged stuck",
        (f"{B}::test_a_stuck_word_is_judged_once_the_intended_one_moved_stuck_lsb",),
    ),
    # -- the words: CRC-32 and the 12-bit packing ----------------------------------------------
    Mutant(
        "crc-poly",
        "triplex/system/words.py",
        "np.uint32(0xEDB88320)",
        "np.uint32(0xEDB88321)",
        "CRC-32: another polynomial",
        ("tests/test_words.py::test_crc32_of_every_row_equals_zlib",),
    ),
    Mutant(
        "crc-final-xor",
        "triplex/system/words.py",
        "return np.asarray(crc ^ np.uint32(0xFFFFFFFF), dtype=np.uint32)",
        "return np.asarray(crc, dtype=np.uint32)",
        "CRC-32: no final inversion",
        ("tests/test_words.py::test_crc32_of_every_row_equals_zlib",),
    ),
    Mutant(
        "crc-no-seq",
        "triplex/system/words.py",
        'struct.pack("<IBBB", seq & 0xFFFFFFFF, kind, sender, receiver)',
        'struct.pack("<IBBB", 0, kind, sender, receiver)',
        "frames: the sequence number is not covered by the CRC",
        ("tests/test_words.py::test_the_sequence_number_is_covered_by_the_crc",),
    ),
    Mutant(
        "word-top",
        "triplex/system/words.py",
        "top = 2**bits - 1",
        "top = 2**bits",
        "check_words: 4096 accepted as a 12-bit word",
        ("tests/test_words.py::test_check_words_bounds_exactly",),
    ),
    Mutant(
        "word-min",
        "triplex/system/words.py",
        "if w.size and int(w.min()) < 0:",
        "if w.size and int(w.min()) < -1:",
        "check_words: -1 accepted as a word",
        ("tests/test_words.py::test_check_words_bounds_exactly",),
    ),
    Mutant(
        "word-endian",
        "triplex/system/words.py",
        'payload = np.ascontiguousarray(w.astype("<u2"))',
        'payload = np.ascontiguousarray(w.astype(">u2"))',
        "frames: words packed big-endian (decoded little-endian)",
        ("tests/test_words.py::test_a_frame_round_trips_every_word",),
    ),
    Mutant(
        "gain-codec-offset",
        "triplex/system/_words_kernels.py",
        "return reference + scale * (w - mid) * lsb",
        "return reference + scale * (w - mid + 1) * lsb",
        "GainCodec.decode: one LSB off",
        ("tests/test_system.py::test_gain_words_round_trip_within_half_an_lsb",),
    ),
    # -- the quantizer --------------------------------------------------------------------------
    Mutant(
        "quantizer-half-even",
        "triplex/_quantizer_kernels.py",
        "code = sign * math.floor(abs(s) + 0.5) + mid",
        "code = float(np.round(s)) + mid",
        "quantizer: halves rounded to even, not away from zero",
        ("tests/test_quantizer.py::test_round_to_nearest_halves_away_from_zero",),
    ),
    Mutant(
        "quantizer-clip",
        "triplex/_quantizer_kernels.py",
        "code = min(max(code, 0.0), float(top))",
        "code = min(max(code, 1.0), float(top))",
        "quantizer: the bottom word 0 is never produced",
        ("tests/test_quantizer.py",),
    ),
    Mutant(
        "quantizer-lsb",
        "triplex/quantizer.py",
        "return 2.0 * float(self.full_scale) / float(2**self.bits)",
        "return 2.0 * float(self.full_scale) / float(2**self.bits - 1)",
        "quantizer: the LSB of a 2**bits - 1 step scale",
        ("tests/test_quantizer.py",),
    ),
    # -- the campaign: seeds, draws, expect, summary bounds ----------------------------------------
    Mutant(
        "run-seed-order",
        "triplex/campaign/plan.py",
        "return np.random.SeedSequence(entropy, spawn_key=(case, run))",
        "return np.random.SeedSequence(entropy, spawn_key=(run, case))",
        "campaign: the run seed's spawn key reversed",
        ("tests/test_campaign_schema.py::test_seeds_and_random_draws_depend_only_on_case_and_run",),
    ),
    Mutant(
        "draw-integers-endpoint",
        "triplex/campaign/plan.py",
        "rng.integers(int(a[0]), int(a[1]), endpoint=True)",
        "rng.integers(int(a[0]), int(a[1]), endpoint=False)",
        "campaign: an integers draw never reaches its upper end",
        (f"{B}::test_the_sweep_draws_are_the_third_child_of_the_run_seed",),
    ),
    Mutant(
        "draw-loguniform-sign",
        "triplex/campaign/plan.py",
        "return sign * math.exp(",
        "return math.exp(",
        "campaign: a negative loguniform range drawn positive",
        (f"{B}::test_the_sweep_draws_are_the_third_child_of_the_run_seed",),
    ),
    Mutant(
        "expect-delay-ge",
        "triplex/campaign/expect.py",
        "late = happens & (delay > lim)",
        "late = happens & (delay >= lim)",
        "expect: a detection delay equal to max_detection_delay fails",
        (
            "tests/test_campaign_run.py::test_expectations_at_just_below_and_just_above_their_limits",
        ),
    ),
    Mutant(
        "expect-happens-le",
        "triplex/campaign/expect.py",
        "(n,)) < duration",
        "(n,)) <= duration",
        "expect: a fault with its onset at the end of the run is judged",
        (
            "tests/test_campaign_run.py::test_expectations_at_just_below_and_just_above_their_limits",
        ),
    ),
    Mutant(
        "expect-db-gt",
        "triplex/campaign/expect.py",
        "~(db >= lim_db)",
        "~(db > lim_db)",
        "expect: isolation_db equal to min_isolation_db fails",
        (
            "tests/test_campaign_run.py::test_expectations_at_just_below_and_just_above_their_limits",
        ),
    ),
    Mutant(
        "expect-false-alarms-ge",
        "triplex/campaign/expect.py",
        "total > expect.max_false_alarms",
        "total >= expect.max_false_alarms",
        "expect: exactly max_false_alarms false alarms fails",
        (
            "tests/test_campaign_run.py::test_expectations_at_just_below_and_just_above_their_limits",
        ),
    ),
    Mutant(
        "cp-one-sided",
        "triplex/campaign/summary.py",
        "return alpha / 2.0, alpha / 2.0",
        "return alpha, alpha",
        "intervals: a two-sided interval with all of 1 - confidence in each tail",
        ("tests/test_campaign_run.py::test_clopper_pearson_is_the_exact_binomial_interval",),
    ),
    Mutant(
        "cp-lower-shape",
        "triplex/campaign/summary.py",
        "stats.beta.ppf(a_lo, k, n - k + 1)",
        "stats.beta.ppf(a_lo, k, n - k)",
        "Clopper-Pearson: a wrong beta shape for the lower bound",
        ("tests/test_campaign_run.py::test_clopper_pearson_is_the_exact_binomial_interval",),
    ),
    Mutant(
        "garwood-upper-dof",
        "triplex/campaign/summary.py",
        "stats.chi2.ppf(1.0 - a_hi, 2 * k + 2)",
        "stats.chi2.ppf(1.0 - a_hi, 2 * k + 1)",
        "Garwood: the upper bound with 2k + 1 degrees of freedom",
        ("tests/test_campaign_run.py::test_clopper_pearson_is_the_exact_binomial_interval",),
    ),
    Mutant(
        "health-window-lt",
        HEALTH_K,
        "chained = since[r, u] <= window",
        "chained = since[r, u] < window",
        "event accounting: an event exactly window after the last one no longer chains",
        ("tests/test_health.py",),
        k="window",
    ),
    Mutant(
        "health-events-gt",
        HEALTH_K,
        "t = event and count[r, u] >= events",
        "t = event and count[r, u] > events",
        "event accounting: isolated at the events + 1-th event",
        ("tests/test_health.py",),
        k="fewer or window",
    ),
    Mutant(
        "health-rising-edge",
        HEALTH_K,
        "event = f[u] and not previous[r, u] and ok[u]",
        "event = f[u] and ok[u]",
        "event accounting: every flagged sample an event (a flag that stays up isolates)",
        ("tests/test_health.py",),
        k="stays_up",
    ),
    Mutant(
        "pairs-opposite-veto",
        HEALTH_K,
        "and both and quiet",
        "and both",
        "plane 1's locator: the third pair's events no longer veto",
        ("tests/test_health.py",),
        k="third_pair",
    ),
    Mutant(
        "hold-release-le",
        "triplex/system/_channel_kernels.py",
        "w = await_steady[row] and k - last_event[row] < release_frames",
        "w = await_steady[row] and k - last_event[row] <= release_frames",
        "the hold released one frame after identify_release",
        ("tests/test_health.py",),
        k="releases_the_hold",
    ),
    Mutant(
        "hold-release-late",
        "triplex/system/channel.py",
        "self._release_frames = round(system.identify_release / self.dt)",
        "self._release_frames = round(2.5 * system.identify_release / self.dt)",
        "the hold released 1 s after the last flag instead of 0.4 s (issue 19's first release)",
        ("tests/test_health.py",),
        k="releases_the_hold",
    ),
    Mutant(
        "agree-no-proof",
        "triplex/system/_agreement_kernels.py",
        "return word, n_ok >= 2 and lo != hi, n_ok > 0",
        "return word, n_ok >= 3 and lo != hi, n_ok > 0",
        "SM(1): a proof needs all three copies (a lost relay hides a two-faced sender)",
        ("tests/test_agreement.py",),
        k="prove",
    ),
    Mutant(
        "agree-median-lower",
        "triplex/system/_agreement_kernels.py",
        "word = total - lo - hi",
        "word = lo",
        "SM(1): three valid copies that differ give the lowest, not their median",
        ("tests/test_agreement.py",),
        k="compiled_decision",
    ),
    Mutant(
        "wrap-count-no-restart",
        "triplex/processors/_output_check_kernels.py",
        "differs_for[r] = differs_for[r] + 1 if differs else 0",
        "differs_for[r] = differs_for[r] + 1 if differs else differs_for[r]",
        "wrap read-back: an equal frame does not restart the count of differing frames",
        ("tests/test_output_check.py",),
        k="wrap_frames_counts",
    ),
)
