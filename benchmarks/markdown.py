"""The results section of docs/benchmarks.md rendered from one ``alan bench --json`` object."""

from __future__ import annotations

from typing import Any

ROWS = (
    ("env_hz", "`env_hz` (kitchen1)", "{:.2f} steps/s", "kitchen/alan_kitchen1/cpu_ms_per_step", "{:.0f} ms a step"),
    ("env_hz_kitchen2", "`env_hz_kitchen2`", "{:.2f} steps/s", "kitchen/alan_kitchen2/cpu_ms_per_step",
     "{:.0f} ms a step"),
    ("franka_kitchen_v1_hz", "`franka_kitchen_v1_hz`", "{:.2f} steps/s", "kitchen/stock_frankakitchen/cpu_ms_per_step",
     "{:.0f} ms a step"),
    ("env_hz_ratio", "`env_hz_ratio`", "{:.1f}", None, ""),
    ("change_ms_per_frame", "`change_ms_per_frame`", "{:.1f} ms", "change_cpu_ms_per_frame", "{:.1f} ms"),
    ("wm_update_ms", "`wm_update_ms` (paper preset)", "{:.0f} ms", "wm_update_cpu_ms", "{:.0f} ms"),
    ("wm_samples_per_s", "`wm_samples_per_s`", "{:.0f} frames/s", None, ""),
    ("cem_ms_per_action", "`cem_ms_per_action` (512 x 10 x 4, 5 members)", "{:.0f} ms", "cem_cpu_ms_per_action",
     "{:.0f} ms"),
    ("cem_ms_per_action_all_cores", "`cem_ms_per_action_all_cores`", "{:.0f} ms", None, ""),
    ("cem_compiled_ms_per_action_all_cores", "`cem_compiled_ms_per_action_all_cores`", "{:.0f} ms", "cem_compile_s",
     "first plan (compiling) {:.0f} s"),
    ("cem_bfloat16", "`cem_bfloat16` (packed rollouts in bfloat16)", "{:.0f}", None, ""),
    ("trajectory_s", "`trajectory_s` (small, alan)", "{:.1f} s", None, ""),
    ("trajectory_plan_ms_per_action", "of which CEM a step", "{:.0f} ms", None, ""),
    ("paper_run_s", "`paper_run_s` (25 + 125 trajectories, extrapolated)", "{:.0f} s", "paper_run_update_s",
     "{:.2f} s an update"),
    ("loop_cem_ms_per_action", "`loop_cem_ms_per_action` (paper, in the loop)", "{:.0f} ms",
     "loop_cem_cpu_ms_per_action", "{:.0f} ms"),
    ("store_append_ms", "`store_append_ms`", "{:.1f} ms", "store_append_cpu_ms", "{:.1f} ms"),
    ("frame_read_ms", "`frame_read_ms`", "{:.2f} ms", None, ""),
    ("list_10k_ms", "`list_10k_ms`", "{:.0f} ms", None, ""),
    ("bytes_per_trajectory", "`bytes_per_trajectory`", "{:,.0f} bytes", None, ""),
    ("label_commit_p999_ms", "`label_commit_p999_ms` (lab's WAL checkpoints)", "{:.1f} ms",
     "label_commit_p999_ms_sqlite_checkpoints", "SQLite's own: {:.1f} ms"),
    ("export_images_ms_per_trajectory", "`export_images_ms_per_trajectory`", "{:.0f} ms", "export_images_s",
     "{:.1f} s for `export_trajectories`"),
    ("export_video_ms_per_trajectory", "`export_video_ms_per_trajectory`", "{:.0f} ms", "export_video_s",
     "{:.1f} s for `export_trajectories`"),
    ("api_label_p50_ms", "`api_label_p50_ms`", "{:.0f} ms", None, ""),
    ("api_label_p99_ms", "`api_label_p99_ms`", "{:.0f} ms", None, ""),
    ("api_label_requests_per_s", "label requests per second", "{:.0f}", "api_label_server_cpu_ms",
     "server {:.2f} ms a label"),
    ("api_label_requests_per_s_worst", "the slowest repeat's", "{:.0f}", "api_repeats", "of {:.0f} repeats"),
    ("api_label_open_idle_p50_ms", "`api_label_open_idle_p50_ms` (100/s offered)", "{:.1f} ms",
     "api_label_open_idle_p50_ms_worst", "worst repeat {:.1f} ms"),
    ("api_label_open_idle_p99_ms", "`api_label_open_idle_p99_ms`", "{:.1f} ms", "api_label_open_idle_p99_ms_worst",
     "worst repeat {:.1f} ms"),
    ("api_label_open_p50_ms", "`api_label_open_p50_ms` (with a small job)", "{:.1f} ms", "api_label_open_p50_ms_worst",
     "worst repeat {:.1f} ms"),
    ("api_label_open_p99_ms", "`api_label_open_p99_ms`", "{:.1f} ms", "api_label_open_p99_ms_worst",
     "worst repeat {:.1f} ms"),
    ("peak_rss_mb", "`peak_rss_mb`", "{:.0f} MiB", None, ""),
)


def results_markdown(figures: dict[str, Any]) -> str:
    """A machine line and a table of the headline figures with their CPU-time twins; figures the
    object lacks (a failed measurement) show as "failed"."""
    machine = figures["machine"]
    load = machine.get("load_average", ["?"])[0]
    load_end = machine.get("load_average_end", ["?"])[0]
    lines = [
        f"{'Quick' if figures.get('quick') else 'Full'} run on {machine['cores']} cores ({machine['cpu']}), device "
        f"{machine['device']}, torch threads {machine['torch_threads']}, torch {machine['torch']}, MuJoCo "
        f"{machine['mujoco']}, Python {machine['python']}; load average {load} at the start, {load_end} at the end; "
        f"{figures['seconds']:.0f} s in all.",
        "",
        "| figure | value | CPU-time twin |",
        "|---|---|---|",
    ]
    for name, title, style, twin, twin_style in ROWS:
        if name.endswith("_worst") and name not in figures:
            continue  # a run from before the API step had repeats
        value = style.format(figures[name]) if name in figures else "failed"
        twin_text = twin_style.format(figures[twin]) if twin and twin in figures else ""
        lines.append(f"| {title} | {value} | {twin_text} |")
    for step, error in figures.get("errors", {}).items():
        lines.append(f"\n{step} failed: {error}")
    return "\n".join(lines) + "\n"
