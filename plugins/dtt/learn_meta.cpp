#include "learn_meta.hpp"

const DttSharedMeta<DttLearnStatus>& dttLearnMeta() {
  static const DttSharedMeta<DttLearnStatus> meta("DttLearnMetaAPI", "DttLearnMeta", true);
  return meta;
}
