// A plain transcription of the published simulator's loop (shared/REFERENCE-SIM.md): Hot-Cold
// (SWS 4, phi 137 deg) following a random-waypoint target in the reference link budget, its
// order of events and bookkeeping, headless. A speed baseline for benchmarks/bench_vs_java.py,
// not a second implementation: its random numbers are java.util.Random's.
// Usage: java ReferenceSim RUNS CYCLES [SIGMA_DB]; prints the mean KPIs.
import java.util.Random;

public final class ReferenceSim {
    static final double SIDE = 100.0, TARGET_STEP = 0.5, ROBOT_STEP = 1.0;
    static final int SWS = 4;
    static final double PHI = Math.toRadians(137.0);

    static double rss(double d) {  // the published link budget: 0 dBm, 0/2 dBi, 2.4 GHz, n 2.8
        double n = 2.8;
        return 0.0 - (n / 2) * 20 * Math.log10(d) - (n / 2) * 20 * Math.log10(2.4e9)
            + (n / 2) * 147.55 + 0.0 + 2.0;
    }

    static double reflect(double v) {
        if (v < 0) return -v;
        if (v > SIDE) return 2 * SIDE - v;
        return v;
    }

    public static void main(String[] args) {
        int runs = Integer.parseInt(args[0]);
        int cycles = Integer.parseInt(args[1]);
        double sigma = args.length > 2 ? Double.parseDouble(args[2]) : 0.0;
        double halt = rss(3.0);
        // the range: where the mean RSS equals the sensitivity (-94 dBm), by bisection
        double lo = 1e-3, hi = 1e6;
        for (int i = 0; i < 200; i++) {
            double mid = 0.5 * (lo + hi);
            if (rss(mid) > -94.0) lo = mid; else hi = mid;
        }
        double range = lo;
        double sumDist = 0, sumRange = 0, sumHalt = 0;
        for (int run = 0; run < runs; run++) {
            Random rng = new Random(run + 1);
            double tx = SIDE / 2, ty = SIDE / 2, wx = tx, wy = ty;
            double rx = tx, ry = ty + range / 2, heading = 0.0;
            double[] window = new double[SWS];
            double[] slot = new double[2];
            int count = 0, s = 0;
            boolean halted = false, first = true;
            double dist = 0;
            int inRange = 0, inHalt = 0;
            double[] lastRead = new double[cycles + 2];
            for (int k = 0; k < cycles; k++) {
                double d0 = Math.hypot(rx - tx, ry - ty);
                if (k > 0) dist += d0;
                if (k >= 2 && lastRead[k - 2] < range) inRange++;
                if (k % 100 == 0) { wx = rng.nextDouble() * SIDE; wy = rng.nextDouble() * SIDE; }
                double gx = wx - tx, gy = wy - ty, g = Math.hypot(gx, gy);
                if (g > 0) {
                    double step = Math.min(TARGET_STEP, g);
                    tx = reflect(tx + step * gx / g);
                    ty = reflect(ty + step * gy / g);
                }
                double d = Math.max(Math.hypot(rx - tx, ry - ty), 1e-3);
                lastRead[k] = d;
                double z = rss(d) + sigma * rng.nextGaussian();
                boolean wasHalted = halted;
                window[count++] = z;
                boolean full = count == SWS;
                double mean = 0;
                if (full) {
                    for (double v : window) mean += v;
                    mean /= SWS;
                    count = 0;
                }
                if (first) {
                    first = false;
                    halted = false;
                    if (full) slot[0] = mean;
                } else if (z >= halt) {
                    halted = true;
                    if (full) { slot[s] = mean; s = 1 - s; }
                } else {
                    halted = false;
                    if (full) {
                        slot[s] = mean;
                        if (s == 1 && slot[1] < slot[0] && !wasHalted) heading += PHI;
                        s = s == 1 ? 0 : 1;
                    }
                }
                if (halted) inHalt++;
                else { rx += ROBOT_STEP * Math.cos(heading); ry += ROBOT_STEP * Math.sin(heading); }
            }
            sumDist += dist / cycles;
            sumRange += inRange;
            sumHalt += inHalt;
        }
        System.out.printf("runs %d, cycles %d: avg distance %.2f m, in range %.1f, in halt %.1f%n",
            runs, cycles, sumDist / runs, sumRange / runs, sumHalt / runs);
    }
}
