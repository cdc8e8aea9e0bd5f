#!/usr/bin/env python3
"""Proves that tests/docs/readme_blocks.py fails where it should and passes where it should, on a
throwaway tree (VSDS_DOCS_ROOT) holding a copy of the demo's results.json. Standard library only:
    python3 tests/docs/readme_blocks_test.py
"""

import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE_ROOT = os.path.dirname(os.path.dirname(HERE))
TOOL = os.path.join(HERE, "readme_blocks.py")
RESULTS = os.path.join(SOURCE_ROOT, "reports", "demo", "results.json")

README = """# fixture

Prose with round inputs (10 kHz, 0.2 s), a literal `12.34 ms` and a [link](data/x/README.md).

<!-- BEGIN generated: reports/demo_tables/runs.md -->
<!-- END generated -->

<!-- BEGIN generated: reports/bench/fake.md -->
<!-- END generated -->

<!-- parameters: inputs -->
| key | value |
|---|---|
| mass | 0.851 kg |

After the table.
"""

BENCH = {
    "context": {"date": "2026-01-01T00:00:00", "num_cpus": 2, "load_avg": [0.1, 0.1, 0.1]},
    "benchmarks": [{"name": "BM_X", "run_type": "iteration", "iterations": 10, "real_time": 12.5,
                    "cpu_time": 12.0, "time_unit": "ns", "p99_ns": 20.0, "ratio": 0.125}],
    "vsds_stamp": {"commit": "abc1234", "date": "2026-01-01 00:00 UTC", "cpu_model": "Test CPU",
                   "arguments": ["--benchmark_min_time=0.2"]},
}


class ReadmeBlocksTest(unittest.TestCase):
    def setUp(self):
        self.root = tempfile.mkdtemp(prefix="readme_blocks_")
        for d in ("reports/demo", "reports/bench", "data/x", "tests/docs"):
            os.makedirs(os.path.join(self.root, d))
        shutil.copy(RESULTS, os.path.join(self.root, "reports/demo/results.json"))
        self.write("reports/bench/fake.json", json.dumps(BENCH))
        self.write("data/x/README.md", "# x\n\nNothing measured here.\n")
        self.write("README.md", README)
        self.write("tests/docs/prose_allowlist.txt", "")
        self.assertEqual(self.run_tool("update")[0], 0)

    def tearDown(self):
        shutil.rmtree(self.root)

    def write(self, rel, text):
        with open(os.path.join(self.root, rel), "w", encoding="utf-8") as f:
            f.write(text)

    def read(self, rel):
        with open(os.path.join(self.root, rel), encoding="utf-8") as f:
            return f.read()

    def run_tool(self, mode):
        env = dict(os.environ, VSDS_DOCS_ROOT=self.root)
        p = subprocess.run([sys.executable, TOOL, mode], env=env, capture_output=True, text=True)
        return p.returncode, p.stdout + p.stderr

    def assert_check(self, ok, *fragments):
        rc, out = self.run_tool("check")
        self.assertEqual(rc == 0, ok, out)
        for f in fragments:
            self.assertIn(f, out)

    def test_fresh_tree_passes_and_blocks_are_filled(self):
        self.assert_check(True)
        readme = self.read("README.md")
        self.assertIn("| case1 | UIE-LQG | yes |", readme)
        self.assertIn("| `BM_X` | 12.5 ns | 12 ns | 10 | p99_ns = 20; ratio = 0.1250 |", readme)
        self.assertIn("Commit abc1234, 2026-01-01 00:00 UTC, Test CPU (2 CPUs)", readme)

    def test_edited_block_fails(self):
        self.write("README.md", self.read("README.md").replace("| case1 | UIE-LQG | yes |",
                                                               "| case1 | UIE-LQG | no |"))
        self.assert_check(False, "README.md:5: the block differs from reports/demo_tables/runs.md")

    def test_results_changed_without_rendering_fails(self):
        data = json.loads(self.read("reports/demo/results.json"))
        data["scenarios"][0]["runs"]["lqg"]["flutter"]["lco"] = True
        self.write("reports/demo/results.json", json.dumps(data))
        self.assert_check(False, "reports/demo_tables/runs.md: not what reports/demo/results.json")

    def test_missing_result_key_is_an_error_not_nan(self):
        data = json.loads(self.read("reports/demo/results.json"))
        del data["scenarios"][1]["runs"]["uie-lqg"]["tracking_nrmse_percent"]
        self.write("reports/demo/results.json", json.dumps(data))
        self.assert_check(False, "key 'scenarios.1.runs.uie-lqg.tracking_nrmse_percent' missing")

    def test_bench_table_edited_by_hand_fails(self):
        self.write("reports/bench/fake.md", self.read("reports/bench/fake.md").replace("12.5", "9.9"))
        self.assert_check(False, "reports/bench/fake.md: not what its .json renders to")

    def test_missing_embedded_file_and_broken_link_fail(self):
        os.remove(os.path.join(self.root, "data/x/README.md"))
        self.write("README.md", self.read("README.md").replace("bench/fake.md -->",
                                                               "bench/gone.md -->"))
        self.assert_check(False, "README.md:3: link to data/x/README.md, which does not exist",
                          "embeds reports/bench/gone.md, which does not exist")

    def test_measured_figure_in_prose_fails_and_allowlist_passes(self):
        self.write("README.md", self.read("README.md") + "It took 12.5 ms and 94.8 % fit.\n")
        self.assert_check(False, "'12.5 ms' in prose looks measured", "'94.8 %' in prose")
        self.write("tests/docs/prose_allowlist.txt",
                   "README.md | took 12.5 ms\n* | 94.8 % fit\n")
        self.assert_check(True)

    def test_table_after_the_parameters_table_is_checked_again(self):
        self.write("README.md", self.read("README.md") + "\n| a | b |\n|---|---|\n| x | 3.14 s |\n")
        self.assert_check(False, "'3.14 s' in prose looks measured")

    def test_pending_count_only_shrinks(self):
        self.write("data/x/README.md", "# x\n\nMeasured 1.25 s and 2.5 ms.\n")
        self.write("tests/docs/prose_allowlist.txt", "pending | data/x/README.md | 2\n")
        self.assert_check(True)
        self.write("data/x/README.md", "# x\n\nMeasured 1.25 s, 2.5 ms and 3.75 µs.\n")
        self.assert_check(False, "data/x/README.md: 3 hand-copied figures in prose, more than the 2")
        self.write("data/x/README.md", "# x\n\nMeasured 1.25 s.\n")
        self.assert_check(False, "1 hand-copied figures left, fewer than the 2 recorded")


if __name__ == "__main__":
    unittest.main()
