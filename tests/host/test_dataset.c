/* test_dataset.c - host/dataset: directions.csv rules and line numbers */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "files/dataset.h"
#include "ogm_err.h"

static char msg[512]; /* the last failure's reason */
#define CHECK_DETAIL msg
#include "../check.h"

#define HDR "theta_deg,phi_deg,file\n"

static int parse(const char *text)
{
	struct dataset *ds = NULL;
	int err = dataset_parse_csv(text, strlen(text), "d", &ds, msg,
	                            sizeof(msg));
	if (err)
		CHECK(ds == NULL);
	dataset_free(ds);
	return err;
}

/* The error is a parse error and its message names LINE. */
static void bad_at(const char *text, int line, const char *what)
{
	char want[64];

	CHECK_EQ(parse(text), OGM_ERR_PARSE);
	snprintf(want, sizeof(want), "directions.csv:%d:", line);
	if (!strstr(msg, want) || (what && !strstr(msg, what))) {
		fprintf(stderr, "expected '%s' ... '%s' in '%s'\n", want,
		        what ? what : "", msg);
		check_failures++;
	}
}

static void test_good(void)
{
	struct dataset *ds = NULL;
	const char *text = "\xef\xbb\xbf" HDR "0,0,t000_p000.exr\r\n"
	                   "\n"
	                   " 15 , 180 , sub/t015_p180.exr \r\n"
	                   "80,-45,\"odd, name.exr\"\n"
	                   "1.5e1,90,\"q\"\"uote.exr\"";
	const struct ogm_direction *r;
	char name[32];

	CHECK_EQ(dataset_parse_csv(text, strlen(text), "/data/x", &ds, msg,
	                           sizeof(msg)),
	         OGM_OK);
	if (!ds)
		return;
	CHECK_EQ(dataset_count(ds), 4);
	r = dataset_at(ds, 1);
	CHECK(r->theta_deg == 15 && r->phi_deg == 180);
	CHECK(!strcmp(r->file, "sub/t015_p180.exr"));
	CHECK(!strcmp(r->base, "t015_p180.exr"));
	CHECK(!strcmp(r->path, "/data/x/sub/t015_p180.exr"));
	CHECK_EQ(r->line, 4);
	CHECK(!strcmp(dataset_at(ds, 2)->file, "odd, name.exr"));
	CHECK(!strcmp(dataset_at(ds, 3)->file, "q\"uote.exr"));
	CHECK_EQ(dataset_find(ds, 80, 315), 2); /* phi modulo 360 */
	CHECK_EQ(dataset_find(ds, 0, 123), -1); /* pole: per azimuth */
	CHECK_EQ(dataset_find(ds, 15, 0), -1);
	CHECK_EQ(dataset_find_base(ds, "t015_p180.exr"), 1);
	dataset_free(ds);

	dataset_filename(name, sizeof(name), 15, 180);
	CHECK(!strcmp(name, "t015_p180.exr"));
	dataset_filename(name, sizeof(name), 80.4, -45);
	CHECK(!strcmp(name, "t080_p315.exr"));
	dataset_filename(name, sizeof(name), 0, 359.7);
	CHECK(!strcmp(name, "t000_p000.exr"));
}

static void test_bad(void)
{
	/* The paper's grid measures the pole at every azimuth. */
	CHECK_EQ(parse(HDR "0,0,a.exr\n0,45,b.exr\n0,315,c.exr\n"), OGM_OK);
	bad_at("", 1, "empty");
	bad_at("theta,phi,file\n0,0,a.exr\n", 1, "header");
	bad_at(HDR "0,0,a.exr,extra\n", 2, "fields");
	bad_at(HDR "0,0,a.exr\n5,0\n", 3, "2 fields");
	bad_at(HDR "\n\n0,x,a.exr\n", 4, "phi_deg");
	bad_at(HDR "91,0,a.exr\n", 2, "theta_deg");
	bad_at(HDR "-1,0,a.exr\n", 2, "theta_deg");
	bad_at(HDR "nan,0,a.exr\n", 2, "theta_deg");
	bad_at(HDR "0x10,0,a.exr\n", 2, "theta_deg");
	bad_at(HDR "1,361,a.exr\n", 2, "phi_deg");
	bad_at(HDR "1,,a.exr\n", 2, "phi_deg");
	bad_at(HDR "1,2,\n", 2, "file");
	bad_at(HDR "1,2,/etc/passwd\n", 2, "relative");
	bad_at(HDR "1,2,../a.exr\n", 2, "relative");
	bad_at(HDR "1,2,a//b.exr\n", 2, "relative");
	bad_at(HDR "1,2,sub/\n", 2, "relative"); /* fuzz_csv found this */
	bad_at(HDR "1,2,\"a.exr\n", 2, "unterminated");
	bad_at(HDR "1,2,\"a\"x.exr\n", 2, "quoted");
	bad_at(HDR "1,2,a\"b.exr\n", 2, "quote");
	bad_at(HDR "1,2,a.exr\n3,4,sub/a.exr\n", 3, "line 2");
	bad_at(HDR "1,2,a.exr\n1,362,b.exr\n", 3, "phi_deg");
	bad_at(HDR "1,2,a.exr\n1,-358,b.exr\n", 3, "already at line 2");
	bad_at(HDR, 1, "no directions");
	{
		static const char nul[] = HDR "1,2,a\0.exr\n";
		struct dataset *ds = NULL;
		CHECK_EQ(dataset_parse_csv(nul, sizeof(nul) - 1, "", &ds, msg,
		                           sizeof(msg)),
		         OGM_ERR_PARSE);
		CHECK(strstr(msg, ":2: NUL") != NULL);
	}
}

static void test_dirs(void)
{
	char dir[64], p[300];
	struct dataset *ds = NULL;
	const double th[2] = {15, 0.25}, ph[2] = {180, 1.0 / 3.0};
	const char *const files[2] = {"t015_p180.exr", "a,b.exr"};

	if (check_tmpdir(dir, sizeof(dir), "test_dataset"))
		return;
	CHECK_EQ(dataset_open(dir, NULL, &ds, msg, sizeof(msg)),
	         OGM_ERR_NOT_FOUND);
	CHECK(strstr(msg, "reflectance/sample") != NULL);
	/* capture layout */
	snprintf(p, sizeof(p), "%s/reflectance", dir);
	mkdir(p, 0755);
	snprintf(p, sizeof(p), "%s/reflectance/crossed", dir);
	mkdir(p, 0755);
	CHECK_EQ(dataset_write_csv(p, th, ph, files, 2, msg, sizeof(msg)),
	         OGM_OK);
	CHECK_EQ(dataset_open(dir, NULL, &ds, msg, sizeof(msg)),
	         OGM_ERR_NOT_FOUND);
	CHECK_EQ(dataset_open(dir, "crossed", &ds, msg, sizeof(msg)), OGM_OK);
	if (ds) {
		CHECK_EQ(dataset_kind(ds), DATASET_CAPTURE);
		CHECK_EQ(dataset_count(ds), 2);
		CHECK(dataset_at(ds, 1)->phi_deg == 1.0 / 3.0);
		CHECK(!strcmp(dataset_at(ds, 1)->file, "a,b.exr"));
		CHECK(!strcmp(dataset_dir(ds), p));
		dataset_free(ds);
	}
	/* import layout = the pass directory itself */
	CHECK_EQ(dataset_open(p, NULL, &ds, msg, sizeof(msg)), OGM_OK);
	CHECK(ds && dataset_kind(ds) == DATASET_IMPORT);
	dataset_free(ds);
	CHECK_EQ(dataset_open("/nonexistent", NULL, &ds, msg, sizeof(msg)),
	         OGM_ERR_NOT_FOUND);
	CHECK_EQ(dataset_write_csv(p, th, ph,
	                           (const char *const[]){"../x", "y"}, 2, msg,
	                           sizeof(msg)),
	         OGM_ERR_INVAL);
	check_rmtree(dir);
}

/* A 1-degree hemisphere grid (32760 rows) parses, and a repeat at its
 * end is found with both line numbers (the check is a sort, not N^2). */
static void test_big(void)
{
	size_t cap = 40u << 20, len = 0;
	char *b = malloc(cap);
	struct dataset *ds = NULL;

	len += (size_t)snprintf(b + len, cap - len, HDR);
	for (int t = 0; t <= 90; t++)
		for (int p = 0; p < 360; p++)
			len += (size_t)snprintf(b + len, cap - len,
			                        "%d,%d,t%03d_p%03d.exr\n", t, p,
			                        t, p);
	CHECK_EQ(dataset_parse_csv(b, len, "", &ds, msg, sizeof(msg)), OGM_OK);
	CHECK(ds && dataset_count(ds) == 91 * 360);
	CHECK(ds && dataset_find(ds, 45, 359) == 45 * 360 + 359);
	dataset_free(ds);
	ds = NULL;
	/* line 2 + 5*360 + 7 holds (5, 7); -353 is 7 modulo 360; the repeat
	 * is line 1 + 91*360 + 1 */
	len += (size_t)snprintf(b + len, cap - len, "5,-353,again.exr\n");
	CHECK_EQ(dataset_parse_csv(b, len, "", &ds, msg, sizeof(msg)),
	         OGM_ERR_PARSE);
	CHECK(strstr(msg, ":32762: direction (5, -353) "
	                  "already at line 1809") != NULL);
	free(b);
}

int main(void)
{
	test_good();
	test_bad();
	test_dirs();
	test_big();
	return check_report();
}
