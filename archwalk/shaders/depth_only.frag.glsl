// Baseline for benchmarks: rasterise and depth-test only.
void main() {
}
