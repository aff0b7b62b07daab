/* acq.c - bench_acq: acquisition time of a plan from the motion model
 *
 *   bench_acq READOUT_S [PLAN.yaml]      (no plan: the paper's default)
 *
 * For one light pass of the plan on the rig's default configuration
 * (rig.h: axis limits, trapezoidal profiles, settle time), using the
 * plan module's own ordering and travel model (plan.h):
 *   exposure_s      sum of the bracket's exposures over all directions
 *   readout_s       frames x READOUT_S (the camera's readout time)
 *   motion_floor_s  a lower bound on the travel of ANY visiting order:
 *                   every direction but the first is entered from some
 *                   other one, so the travel is at least the sum over
 *                   directions of the quickest move into each, minus the
 *                   largest such term, plus the quickest move from park
 *                   (theta 0, phi 0) to any direction
 *   travel_s        travel of plan_order()'s order (what capture uses)
 *   travel_naive_s  travel in the plan's own order
 *   settle_s        directions x the rig's settle time
 * and the model totals: floor = exposure + readout + motion floor;
 * ordered = exposure + readout + travel + settle; naive likewise.
 * Prints one JSON object.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "ogm_err.h"
#include "rig/plan.h" // plan_order, plan_travel_s
#include "rig/rig.h"  // rig_defaults

int main(int argc, char **argv)
{
	struct plan p;
	struct rig r;
	size_t *order;
	double readout, cost = 0, naive = 0, floor_in = 0, max_in = 0;
	double park_min = INFINITY, expo, frames;
	struct plan_dir park = {0, 0, 0};

	if (argc < 2 || argc > 3 || !((readout = atof(argv[1])) >= 0)) {
		fprintf(stderr, "usage: bench_acq READOUT_S [PLAN.yaml]\n");
		return 2;
	}
	rig_defaults(&r);
	if ((argc == 3 ? plan_load(&p, argv[2]) : plan_defaults(&p)) ||
	    plan_check(&p, &r, 0, 0))
		return 1;
	order = malloc(p.ndirs * sizeof(*order));
	if (!order || plan_order(&p, &r, order, &cost, &naive))
		return 1;
	for (size_t d = 0; d < p.ndirs; d++) {
		double best = INFINITY;
		for (size_t e = 0; e < p.ndirs; e++)
			if (e != d) {
				double t = plan_travel_s(&r, &p.dirs[e],
				                         &p.dirs[d]);
				if (t < best)
					best = t;
			}
		if (p.ndirs == 1)
			best = 0;
		floor_in += best;
		if (best > max_in)
			max_in = best;
		double t = plan_travel_s(&r, &park, &p.dirs[d]);
		if (t < park_min)
			park_min = t;
	}
	expo = plan_bracket_s(&p) * (double)p.ndirs;
	frames = (double)p.nexposures * (double)p.ndirs;
	{
		double mfloor = floor_in - max_in + park_min;
		double settle = (double)p.ndirs * r.settle_ms / 1e3;
		double fl = expo + frames * readout + mfloor;
		double ord = expo + frames * readout + cost + settle;
		double nai = expo + frames * readout + naive + settle;
		printf("{\"directions\": %zu, \"exposures\": %u, "
		       "\"bracket_s\": %.6f, \"exposure_s\": %.6f, "
		       "\"readout_s\": %.6f, \"motion_floor_s\": %.6f, "
		       "\"travel_s\": %.6f, \"travel_naive_s\": %.6f, "
		       "\"settle_s\": %.6f, \"floor_s\": %.6f, "
		       "\"model_ordered_s\": %.6f, \"model_naive_s\": %.6f}\n",
		       p.ndirs, p.nexposures, plan_bracket_s(&p), expo,
		       frames * readout, mfloor, cost, naive, settle, fl, ord,
		       nai);
	}
	free(order);
	plan_clear(&p);
	return 0;
}
