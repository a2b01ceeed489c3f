// BO-VAE as an ask/tell estimator (estimator.hpp): the BO loop of bayes_opt.hpp in the latent space,
// each proposal decoded as one batch (the decoder's float32 GEMMs round differently for another
// number of rows, so θ(z) is fixed by the estimator's own batch, never by what else runs with it).

#include "core/inference/bayes_opt_estimator.hpp"

#include <string>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

namespace {

class LatentBoEstimator final : public BayesOptEstimator {
 public:
  LatentBoEstimator(VaeEngine& decoder, const VaeNormalisation& normalisation, const BayesOptOptions& bo,
                    const ThetaDecoding& decoding)
      : decoder_(decoder), normalisation_(normalisation), decoding_(decoding) {
    check_bayes_opt_options(bo, "bo-vae");
    if (decoding.binary && !(decoding.threshold > 0.0 && decoding.threshold < 1.0)) {
      throw InputError("bo-vae: the binary decoding's threshold must lie in (0, 1), not " +
                       std::to_string(decoding.threshold));
    }
    bo_ = bo;
    report_.method = "bo-vae";
    report_.budget = bo_.budget;
  }

 private:
  MatrixRM fields_of(const MatrixRM& points) override { return decode_theta(decoder_, normalisation_, points, decoding_); }
  long stage() const override { return state_.iterations; }
  void budget_spent() override { stop("budget"); }

  VaeEngine& decoder_;
  VaeNormalisation normalisation_;
  ThetaDecoding decoding_;
};

}  // namespace

std::unique_ptr<Estimator> make_latent_bo_estimator(VaeEngine& decoder, const VaeNormalisation& normalisation,
                                                    const BayesOptOptions& bo, const ThetaDecoding& decoding) {
  return std::make_unique<LatentBoEstimator>(decoder, normalisation, bo, decoding);
}

}  // namespace cardiobo
