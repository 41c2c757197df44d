"""Benchmark task suites and their natural-language task descriptions."""

from tgdt.tasks.descriptions import (
    TEMPLATE,
    TaskDescription,
    TaskStats,
    as_text,
    describe_test_task,
    describe_trajectory,
    infer_task_stats,
    load_task_stats,
    task_intent,
    with_trajectory_return,
)
from tgdt.tasks.suite import FAMILIES, TaskSuite, available_suites, load_suite

__all__ = [
    "FAMILIES",
    "TEMPLATE",
    "TaskDescription",
    "TaskStats",
    "TaskSuite",
    "as_text",
    "available_suites",
    "describe_test_task",
    "describe_trajectory",
    "infer_task_stats",
    "load_suite",
    "load_task_stats",
    "task_intent",
    "with_trajectory_return",
]
