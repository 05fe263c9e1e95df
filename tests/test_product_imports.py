"""The product path stands alone: its modules load nothing of the simulator or the harness."""

import subprocess
import sys

PRODUCT = ("dyngrasp.cell", "dyngrasp.presets", "dyngrasp.service.control_node",
           "dyngrasp.service.perceive_node", "dyngrasp.service.client", "dyngrasp.client",
           "dyngrasp.perception.detector", "dyngrasp.perception.frame_perception",
           "dyngrasp.perception.factory", "dyngrasp.learned.detector",
           "dyngrasp.association.grasp_tracker", "dyngrasp.association.embedder",
           "dyngrasp.control.algorithm1", "dyngrasp.control.servo", "dyngrasp.control.trackers",
           "dyngrasp.control.predictors", "dyngrasp.control.target_estimate",
           "dyngrasp.control.strategy", "dyngrasp.control.imm")


def test_the_product_nodes_import_nothing_of_the_simulator_or_the_harness():
    code = ("import sys, importlib\n"
            f"for m in {PRODUCT!r}: importlib.import_module(m)\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] == 'sim_fish' "
            "or m.startswith('dyngrasp.eval'))\n"
            "print(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"the product path loaded: {out.stdout.strip()}"
