/* cmd_merge.h - `ogm merge` (cmd_merge.c) */
#ifndef OGM_CMD_MERGE_H
#define OGM_CMD_MERGE_H

/* `ogm merge`: a bracket of raw frame EXRs -> one HDR EXR + mask. */
int cmd_merge(int argc, char **argv);

#endif /* OGM_CMD_MERGE_H */
