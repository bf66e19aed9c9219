// `cycles-filter bench`: speed against error on a folder of Blender renders.
#pragma once

int bench_main(int argc, char** argv);
