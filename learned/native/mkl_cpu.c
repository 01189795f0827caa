/* Built by scripts/setup.sh into .venv/lib/libplanopt_mkl_cpu.so; loaded by
 * learned.mkl_kernels before torch (see that module for why).
 *
 * oneMKL (statically linked into torch's CPU build) asks this function whether the CPU is
 * Intel's before it picks a code path; on any other vendor it runs generic kernels. Saying
 * yes makes it choose by the CPU's instruction-set flags alone, as it does on Intel CPUs.
 * The arithmetic stays IEEE float32; only the kernels' blocking differs. */
int mkl_serv_intel_cpu_true(void) { return 1; }
