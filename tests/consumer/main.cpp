#include <libfilter/filter.hpp>

#include <cstdio>

int main(int argc, char** argv) {
    if (argc != 3) return 2;
    try {
        lf::PassSet in(argv[1]);
        lf::Filter f("bilateral");
        f.setPassSet(in);
        f.commit();
        f.execute();
        in.write(argv[2]);
        std::printf("denoised %dx%d with libfilter %s\n", in.width(), in.height(), lfGetVersionString());
    } catch (const lf::Exception& e) {
        std::fprintf(stderr, "%s\n", e.what());
        return 1;
    }
    return 0;
}
