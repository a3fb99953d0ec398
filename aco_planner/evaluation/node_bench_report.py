"""The sentences ``python -m aco_planner node-bench`` prints from its figures."""


def describe(out):
    """Print the figures of :func:`aco_planner.evaluation.node_bench.main` as sentences."""
    print(f"{out['calls']} calls of each on the paper world, node in its own process:")
    for kind, label in (('getplan', 'GetPlan'), ('action', 'ComputePathToPose')):
        if f'{kind}_round_trip_ms_median' not in out:
            continue
        print(f"{label}: round trip median {out[f'{kind}_round_trip_ms_median']:.2f} ms, "
              f"core planning median {out[f'{kind}_planning_ms_median']:.2f} ms; overhead "
              f"(round trip - planning) median {out[f'{kind}_overhead_ms_median']:.2f} ms, "
              f"90th percentile {out[f'{kind}_overhead_ms_p90']:.2f} ms")
    if 'cancel_to_end_ms_median' in out:
        print(f"{out['cancels']} goals cancelled 1 s into a 5 s plan: cancel request to "
              f"CANCELED result median {out['cancel_to_end_ms_median']:.1f} ms, max "
              f"{out['cancel_to_end_ms_max']:.1f} ms; one colony iteration "
              f"{out['iteration_ms_median']:.1f} ms (median), "
              f"{out['iteration_ms_max']:.1f} ms (max)")
    if 'mixed_ends' in out:
        print(f"{out['mixed']} goals in turn success / cancel / preempt: "
              + ', '.join(f'{k} {v}' for k, v in out['mixed_ends'].items())
              + f"; /diagnostics statuses {out['mixed_diagnostics']}; each ended exactly "
              f"once: {out['mixed_each_once']}")
    if 'storm_goals' in out:
        print(f"storm: {out['storm_goals']} goals at {out['storm_rate']:g}/s, "
              f"{out['storm_cancels']} cancelled: {out['storm_responses']} goal responses, "
              f"{out['storm_results']} results of {out['storm_accepted']} accepted "
              f"(statuses {out['storm_statuses']}); longest wait for a response "
              f"{out['storm_response_wait_max_s']:.3f} s")
    if 'through_goals' in out:
        print(f"ComputePathThroughPoses of {out['through_goals']} goals, max_planning_time "
              f"{out['through_limit_s']:g} s: answered in {out['through_answer_s']:.2f} s "
              f"({out['through_code']}: {out['through_msg']}); a GetPlan sent 0.5 s after "
              f"it answered in {out['through_getplan_s']:.2f} s")
    if 'map_plan_s' in out:
        print(f"{out['map']}: world loaded in {out['map_load_s']:.1f} s (get_parameters "
              f"meanwhile at most {1e3 * out['map_load_get_parameters_s_max']:.0f} ms); a "
              f"{out['map_limit_s']:g} s plan answered in {out['map_plan_s']:.2f} s "
              f"({out['map_plan_poses']} poses; /diagnostics said {out['map_codes']}); while "
              f"it ran, {out['map_get_parameters']} "
              'get_parameters round trips: median '
              f"{1e3 * out['map_get_parameters_s_median']:.0f} ms, max "
              f"{1e3 * out['map_get_parameters_s_max']:.0f} ms; a goal cancelled 1 s in: cancel "
              f"answered in {1e3 * out['map_cancel_response_s']:.0f} ms, its result "
              f"({out['map_cancel_status']}) {out['map_cancel_result_s']:.2f} s after the "
              f"cancel; a short GetPlan sent 1 s in answered {out['map_second_s']:.2f} s later")
    if 'big_markers' in out:
        print(f"{out['big_markers']} cube markers as the world: the first GetPlan answered in "
              f"{out['big_getplan_s']:.2f} s ({out['big_getplan_code']}, max_planning_time "
              f"{out['big_limit_s']:g} s); get_parameters meanwhile "
              f"{1e3 * out['big_get_parameters_s']:.0f} ms; SIGINT with the build running: "
              f"exit code {out['big_sigint_exit_code']} in {out['big_sigint_exit_s']:.2f} s")
    if 'valid_poses' in out:
        for kind, label in (('valid', 'a valid path'), ('invalid', 'a path through the hills')):
            print(f"IsPathValid of {label} of {out[f'{kind}_poses']} poses, "
                  f"{out['valid_calls']} calls: answered "
                  f"{out[f'{kind}_after_send_ms_median']:.1f} ms after it was sent (median; "
                  f"95th percentile {out[f'{kind}_after_send_ms_p95']:.1f}, max "
                  f"{out[f'{kind}_after_send_ms_max']:.1f}); round trip median "
                  f"{out[f'{kind}_round_trip_ms_median']:.1f} ms, of which this Python "
                  f"client's conversion while sending {out[f'{kind}_send_ms_median']:.1f} ms; "
                  f"{out[f'{kind}_invalid_median']:.0f} poses invalid")
