function build_mex(prefix)
% BUILD_MEX  Build mrsusp_simulate, mrsusp_read and mrsusp_identify with
% MATLAB's mex against an installed mrsusp (Octave needs none of this:
% `cmake --build` makes them with mkoctfile --mex, `cmake --install` puts
% them in <prefix>/lib/mrsusp/octave).
%
%   build_mex('/usr/local')   % the prefix mrsusp was installed into
%
% Run it where it lies: in <prefix>/share/mrsusp/matlab (the MEX sources and
% the CLI's option engine they use, installed beside it, in bind/) or in the
% octave/ folder of an mrsusp source tree. The MEX files are written here;
% addpath this folder. Not tested here (no MATLAB on the build machines):
% the sources use only the classic MEX API that Octave's tests run.
if nargin < 1
  prefix = '/usr/local';
end
here = fileparts(mfilename('fullpath'));
if exist(fullfile(here, 'bind'), 'dir')   % installed
  bind = fullfile(here, 'bind');
  srcs = dir(fullfile(bind, '*.c'));
  common = fullfile(bind, {srcs.name});
  inc = {['-I' bind]};
else                                       % a source tree
  root = fullfile(here, '..');
  srcs = dir(fullfile(root, 'src', 'cli', '*.c'));
  names = setdiff({srcs.name}, {'main.c'});
  common = [fullfile(root, 'src', 'cli', names), {fullfile(root, 'python', 'csrc', 'bind.c')}];
  inc = {['-I' fullfile(root, 'src', 'cli')], ['-I' fullfile(root, 'python', 'csrc')]};
end
libdir = fullfile(prefix, 'lib');
if ~exist(fullfile(libdir, 'libmrsusp.so'), 'file')
  d = dir(fullfile(prefix, 'lib', '*', 'libmrsusp.so'));   % Debian multiarch
  if ~isempty(d)
    libdir = d(1).folder;
  end
end
for f = {'mrsusp_simulate', 'mrsusp_read', 'mrsusp_identify'}
  mex(['-I' fullfile(prefix, 'include')], inc{:}, ['-I' here], ...
      'CFLAGS=$CFLAGS -std=c11 -D_POSIX_C_SOURCE=200809L', ...
      fullfile(here, [f{1} '.c']), fullfile(here, 'mrs_mex.c'), common{:}, ...
      ['-L' libdir], '-lmrsusp', ['LDFLAGS=$LDFLAGS -Wl,-rpath,' libdir], '-outdir', here);
end
end
