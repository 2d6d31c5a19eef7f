// benchmarks/prototypes/fast_exp.patch applied: g++ -O2 -march=native -std=c++17 -I constitutive/src
// benchmarks/prototypes/fast_exp_accuracy.cpp && ./a.out -- fast_exp / fast_expm1 against long-double
// references over 2e7 arguments (worst ulp, and how often they differ from std::exp / std::expm1)
#include "fast_exp.hpp"
#include <cstdio>
#include <random>
#include <cmath>
using namespace nanopress::constitutive::detail;
double ulps(double a, double ref){ if(a==ref) return 0; return std::fabs(a-ref)/ (std::nextafter(std::fabs(ref), INFINITY)-std::fabs(ref)); }
int main(){
  std::mt19937_64 g(1);
  double worst_e=0, worst_m=0, xe=0, xm=0; long diff_e=0, diff_m=0; long n=20000000;
  std::uniform_real_distribution<double> U(-700,700), L(-320,0), S(0,1);
  for(long i=0;i<n;i++){
    double x = (i%3==0)? U(g) : (i%3==1 ? std::pow(10.0, L(g))*(S(g)<0.5?-1:1) : (S(g)-0.5)*2);
    long double re = expl((long double)x), rm = expm1l((long double)x);
    double fe=fast_exp(x), fm=fast_expm1(x);
    double ue=ulps(fe,(double)re), um=ulps(fm,(double)rm);
    if(fe!=std::exp(x)) diff_e++;
    if(fm!=std::expm1(x)) diff_m++;
    if(ue>worst_e){worst_e=ue;xe=x;}
    if(um>worst_m){worst_m=um;xm=x;}
  }
  printf("exp worst %.3f ulp at %a, differs from std %ld of %ld\nexpm1 worst %.3f ulp at %a, differs %ld\n",worst_e,xe,diff_e,n,worst_m,xm,diff_m);
}
