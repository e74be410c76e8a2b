// Thin C++ adapter: OpenCV's fastNlMeansDenoising behind a C function (benchmark only).
#include <opencv2/core.hpp>
#include <opencv2/photo.hpp>
#include <cstdint>

extern "C" int uhpc_bench_opencv_nlm(const uint8_t *in, uint8_t *out, int w, int h, float hval,
                                     int tmpl, int search, int threads)
{
    try {
        cv::setNumThreads(threads);
        cv::Mat src(h, w, CV_8UC1, const_cast<uint8_t *>(in)), dst(h, w, CV_8UC1, out);
        cv::fastNlMeansDenoising(src, dst, hval, tmpl, search);
        return dst.data == out ? 0 : -1;
    } catch (...) {
        return -1;
    }
}
