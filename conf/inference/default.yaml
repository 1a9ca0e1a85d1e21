# @package inference
# How the networks of the cells (DL pilots and assistants, SB3 actors, the crash GRU) and of the
# pilot selection's solo flights (conf/select_pilots.yaml) are evaluated:
# torch (eager fp32, the reference), onnx (ONNX Runtime, fp32, CPU, one thread; each network
# exported, or read from the export cache (vip.policies.onnx_cache), when its policy is built) or auto (per architecture, the runtime `auto`
# names: torch, onnx or onnx_unrolled, ONNX Runtime on the network with its recurrent layers
# written out as time steps, vip.models.unrolled; an architecture it does not list: torch). auto is
# the default: every network it puts on ONNX Runtime stays within 1e-6 of eager per call
# (tests/test_onnx_runtime.py), and it makes the grid faster (README, Benchmarks). A runtime other than torch is part of the
# cells' resume and baseline keys (vip.cells.semantic_config); torch cells keep the keys they had.
runtime: auto
# benchmarks/inference.py, idle 2-core machine, 1 thread: ONNX Runtime is faster than eager for
# every architecture at 1, 30 and 330 rows (0.19–0.88 of eager's time) except the plain RNN at
# 30 and 330 rows (1.24×, 1.86× eager's), whose unrolled form takes 0.34–0.53 of eager's time
# (fused ONNX ops are the faster form of the LSTMs and GRUs), all within 1e-6 of eager
auto: {mlp: onnx, rnn: onnx_unrolled, lstm: onnx, gru: onnx, crash_gru: onnx, sac_actor: onnx, td3_actor: onnx}
