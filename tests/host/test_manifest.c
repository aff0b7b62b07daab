/* test_manifest.c - host/manifest: round trip, validation, checksums */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "files/manifest.h"
#include "ogm_err.h"

static char msg[512]; /* the last failure's reason */
#define CHECK_DETAIL msg
#include "../check.h"

static char dir[256];

static void write_text(const char *rel, const char *text)
{
	char p[512];
	FILE *f;

	snprintf(p, sizeof(p), "%s/%s", dir, rel);
	f = fopen(p, "w");
	fputs(text, f);
	fclose(f);
}

static int parse(const char *text)
{
	struct manifest *m = NULL;
	int err = manifest_parse(text, strlen(text), &m, msg, sizeof(msg));
	if (err)
		CHECK(m == NULL);
	manifest_free(m);
	return err;
}

static void test_round_trip(void)
{
	struct manifest *m = manifest_new(), *back = NULL;
	struct manifest_entry e;
	const struct manifest_entry *g;
	char path[512], sw[96];

	CHECK(m != NULL);
	mkdir(strcat(strcpy(path, dir), "/hdr"), 0755);
	write_text("hdr/a.exr", "abc");
	CHECK_EQ(manifest_set(m, "rig",
	                      json_pack("{s:i, s:[i,i]}", "collision_mdeg",
	                                5000, "steps", 1, 2),
	                      msg, sizeof(msg)),
	         OGM_OK);
	CHECK_EQ(manifest_set(m, "sample", json_string("silk-red"), msg,
	                      sizeof(msg)),
	         OGM_OK);
	CHECK_EQ(manifest_set(m, "captures", json_array(), msg, sizeof(msg)),
	         OGM_ERR_INVAL);

	manifest_entry_init(&e);
	strcpy(e.pass, "crossed");
	e.theta_deg = 15;
	e.phi_deg = 180;
	e.has_positions = 1;
	for (int i = 0; i < MANIFEST_AXES; i++)
		e.position_steps[i] = -1000 * i + 7;
	e.nexposures = 2;
	e.exposure_s[0] = 0.0025;
	e.exposure_s[1] = 1.0 / 3.0; /* must survive exactly */
	e.rig_time_us_start = 123456789012LL;
	e.rig_time_us_end = 123456789999LL;
	strcpy(e.utc, "2026-12-15T01:30:00Z");
	e.light_polarizer_deg = 90;
	e.analyzer_in = 1;
	e.analyzer_deg = 0.5;
	CHECK_EQ(
	        manifest_entry_add_file(&e, dir, "hdr/a.exr", msg, sizeof(msg)),
	        OGM_OK);
	/* SHA-256("abc"), FIPS 180-2 example */
	CHECK(!strcmp(e.files[0].sha256, "ba7816bf8f01cfea414140de5dae2223b0"
	                                 "0361a396177a9cb410ff61f20015ad"));
	CHECK_EQ(manifest_entry_add_file(&e, dir, "../x", msg, sizeof(msg)),
	         OGM_ERR_INVAL);
	CHECK_EQ(manifest_entry_add_file(&e, dir, "hdr/none.exr", msg,
	                                 sizeof(msg)),
	         OGM_ERR_NOT_FOUND);
	CHECK_EQ(manifest_put(m, &e, msg, sizeof(msg)), OGM_OK);
	e.theta_deg = 16;
	e.light_polarizer_deg = NAN; /* no polarizer */
	e.analyzer_in = 0;
	CHECK_EQ(manifest_put(m, &e, msg, sizeof(msg)), OGM_OK);
	e.nexposures = 1; /* replaces the (crossed, 16, 180) entry */
	CHECK_EQ(manifest_put(m, &e, msg, sizeof(msg)), OGM_OK);
	CHECK_EQ(manifest_count(m), 2);

	snprintf(path, sizeof(path), "%s/manifest.json", dir);
	CHECK_EQ(manifest_write(m, path, msg, sizeof(msg)), OGM_OK);
	CHECK_EQ(manifest_read(path, &back, msg, sizeof(msg)), OGM_OK);
	if (back) {
		CHECK_EQ(manifest_count(back), 2);
		g = manifest_find(back, "crossed", 15, 180);
		CHECK(g != NULL);
		if (g) {
			CHECK(g->exposure_s[1] == 1.0 / 3.0);
			CHECK_EQ(g->position_steps[4], -3993);
			CHECK_EQ(g->rig_time_us_start, 123456789012LL);
			CHECK(g->analyzer_in == 1 && g->analyzer_deg == 0.5);
			CHECK(g->light_polarizer_deg == 90);
			CHECK(!strcmp(g->utc, "2026-12-15T01:30:00Z"));
			CHECK_EQ(g->nfiles, 1);
		}
		g = manifest_find(back, "crossed", 16, 180);
		CHECK(g && g->nexposures == 1 &&
		      isnan(g->light_polarizer_deg) && !g->analyzer_in);
		CHECK(manifest_find(back, "sample", 15, 180) == NULL);
		CHECK(!strcmp(json_string_value(manifest_get(back, "sample")),
		              "silk-red"));
		CHECK_EQ(json_integer_value(json_object_get(
		                 manifest_get(back, "rig"), "collision_mdeg")),
		         5000);
		CHECK(strstr(manifest_software(back, sw, sizeof(sw)),
		             "(build ") != NULL);
		CHECK_EQ(manifest_verify(back, dir, msg, sizeof(msg)), OGM_OK);
		/* a changed file is caught */
		write_text("hdr/a.exr", "abd");
		CHECK_EQ(manifest_verify(back, dir, msg, sizeof(msg)),
		         OGM_ERR_CRC);
		CHECK(strstr(msg, "hdr/a.exr") != NULL);
		unlink(strcat(strcpy(path, dir), "/hdr/a.exr"));
		CHECK_EQ(manifest_verify(back, dir, msg, sizeof(msg)),
		         OGM_ERR_NOT_FOUND);
	}
	manifest_free(back);
	manifest_free(m);
}

/* The camera profile's record: written, read back, found by path,
 * verified; a bad record refused on read. */
static void test_profile(void)
{
	struct manifest *m = manifest_new(), *back = NULL;
	char path[512];

	CHECK(m != NULL);
	CHECK(manifest_profile(m) == NULL);
	write_text("camera_profile.json", "abc");
	CHECK_EQ(manifest_set_profile(m, dir, "camera_profile.json", msg,
	                              sizeof(msg)),
	         OGM_OK);
	CHECK_EQ(manifest_set_profile(m, dir, "none.json", msg, sizeof(msg)),
	         OGM_ERR_NOT_FOUND);
	snprintf(path, sizeof(path), "%s/manifest.json", dir);
	CHECK_EQ(manifest_write(m, path, msg, sizeof(msg)), OGM_OK);
	CHECK_EQ(manifest_read(path, &back, msg, sizeof(msg)), OGM_OK);
	if (back) {
		const struct manifest_file *f = manifest_profile(back);
		CHECK(f && !strcmp(f->path, "camera_profile.json") &&
		      f->size == 3 &&
		      !strcmp(f->sha256, "ba7816bf8f01cfea414140de5dae2223b0"
		                         "0361a396177a9cb410ff61f20015ad"));
		CHECK(manifest_find_file(back, "camera_profile.json") == f);
		CHECK_EQ(manifest_verify(back, dir, msg, sizeof(msg)), OGM_OK);
		write_text("camera_profile.json", "abd");
		CHECK_EQ(manifest_verify(back, dir, msg, sizeof(msg)),
		         OGM_ERR_CRC);
		CHECK(strstr(msg, "camera_profile.json") != NULL);
		CHECK_EQ(manifest_set(back, "camera_profile", json_null(), msg,
		                      sizeof(msg)),
		         OGM_ERR_INVAL);
	}
	manifest_free(back);
	manifest_free(m);
	CHECK_EQ(parse("{\"format\":\"ogm-dataset\",\"format_version\":1,"
	               "\"camera_profile\":{\"path\":\"../p.json\","
	               "\"sha256\":\"ba7816bf8f01cfea414140de5dae2223b00361a3"
	               "96177a9cb410ff61f20015ad\"}}"),
	         OGM_ERR_FORMAT);
	CHECK_EQ(parse("{\"format\":\"ogm-dataset\",\"format_version\":1,"
	               "\"camera_profile\":7}"),
	         OGM_ERR_FORMAT);
}

#define HEAD "{\"format\":\"ogm-dataset\",\"format_version\":1,"
#define CAP(body) HEAD "\"captures\":[{" body "}]}"
#define OKCAP "\"pass\":\"sample\",\"theta_deg\":15,\"phi_deg\":0"

static void test_bad(void)
{
	struct manifest *m = NULL;

	CHECK_EQ(parse(HEAD "\"captures\":[]}"), OGM_OK);
	CHECK_EQ(parse(CAP(OKCAP)), OGM_OK);
	/* unknown keys are kept, not rejected (forward compatibility) */
	CHECK_EQ(parse(HEAD "\"future\":{\"x\":1}}"), OGM_OK);

	CHECK_EQ(parse("{\"format\":\"ogm-dataset\",\n\"format_version\":1,"),
	         OGM_ERR_PARSE);
	CHECK(strstr(msg, "line 2") != NULL);
	CHECK_EQ(parse(""), OGM_ERR_PARSE);
	CHECK_EQ(parse("[]"), OGM_ERR_FORMAT);
	CHECK_EQ(parse("{\"format\":\"x\",\"format_version\":1}"),
	         OGM_ERR_FORMAT);
	/* the previous version reads, the current one too, others not */
	CHECK_EQ(parse("{\"format\":\"ogm-dataset\",\"format_version\":2}"),
	         OGM_OK);
	CHECK_EQ(parse("{\"format\":\"ogm-dataset\",\"format_version\":3}"),
	         OGM_ERR_VERSION);
	CHECK(strstr(msg, "1..2") != NULL);
	CHECK_EQ(parse("{\"format\":\"ogm-dataset\",\"format_version\":0}"),
	         OGM_ERR_VERSION);
	CHECK_EQ(parse(HEAD "\"format\":\"ogm-dataset\"}"), OGM_ERR_PARSE);
	CHECK_EQ(parse(HEAD "\"captures\":{}}"), OGM_ERR_FORMAT);
	CHECK_EQ(parse(HEAD "\"software\":3}"), OGM_ERR_FORMAT);
	CHECK_EQ(parse(CAP("\"theta_deg\":15,\"phi_deg\":0")), OGM_ERR_FORMAT);
	CHECK(strstr(msg, "captures[0]") != NULL);
	CHECK(strstr(msg, "\"pass\"") != NULL);
	CHECK_EQ(parse(CAP("\"pass\":\"s\",\"theta_deg\":\"15\","
	                   "\"phi_deg\":0")),
	         OGM_ERR_FORMAT);
	CHECK_EQ(parse(CAP("\"pass\":\"s\",\"theta_deg\":95,\"phi_deg\":0")),
	         OGM_ERR_FORMAT);
	CHECK_EQ(parse(CAP(OKCAP ",\"position_steps\":[1,2,3]")),
	         OGM_ERR_FORMAT);
	CHECK_EQ(parse(CAP(OKCAP ",\"position_steps\":[1,2,3,4,1e3]")),
	         OGM_ERR_FORMAT);
	CHECK_EQ(parse(CAP(OKCAP ",\"exposures_s\":[0.1,0]")), OGM_ERR_FORMAT);
	CHECK_EQ(parse(CAP(OKCAP ",\"rig_time_us\":[1]")), OGM_ERR_FORMAT);
	CHECK_EQ(parse(CAP(OKCAP ",\"polarizer\":{\"analyzer\":\"half\"}")),
	         OGM_ERR_FORMAT);
	CHECK_EQ(parse(CAP(OKCAP ",\"files\":[{\"path\":\"a\","
	                         "\"sha256\":\"00\"}]")),
	         OGM_ERR_FORMAT);
	CHECK_EQ(parse(CAP(OKCAP
	                   ",\"files\":[{\"path\":\"/etc/passwd\",\"sha256\":"
	                   "\"ba7816bf8f01cfea414140de5dae2223b00361a396177a9"
	                   "cb410ff61f20015ad\"}]")),
	         OGM_ERR_FORMAT);
	CHECK_EQ(parse(HEAD "\"captures\":[{" OKCAP "},{" OKCAP "}]}"),
	         OGM_ERR_FORMAT); /* duplicate */
	CHECK_EQ(manifest_read("/nonexistent/manifest.json", &m, msg,
	                       sizeof(msg)),
	         OGM_ERR_NOT_FOUND);
	CHECK(m == NULL);
}

int main(void)
{
	if (check_tmpdir(dir, sizeof(dir), "test_manifest"))
		return check_report();
	test_round_trip();
	test_bad();
	test_profile();
	if (!check_failures)
		check_rmtree(dir);
	return check_report();
}
